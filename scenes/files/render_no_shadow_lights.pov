// Render test: no_shadow objects (a mesh and an instance), a shadowless fill light, a
// faded light, ambient_light, specular, phong with brilliance, smooth instances.
#version 3.7;
global_settings { assumed_gamma 1.0 ambient_light <0.8, 0.9, 1> }
camera { location <0, 3, -6> look_at <0, 0.5, 0> right x*4/3 angle 55 }
light_source { <-3, 6, -2> color rgb <1, 0.9, 0.8> }
light_source { <3, 4, -3> color rgb <0.3, 0.3, 0.4> shadowless }
light_source { <0, 8, 2> color rgb <0.8, 0.8, 1> fade_distance 4 fade_power 2 }
background { color rgb <0.1, 0.1, 0.2> }
mesh2 { vertex_vectors { 4, <-4,0,-4>, <4,0,-4>, <4,0,4>, <-4,0,4> } face_indices { 2, <0,1,2>, <0,2,3> }
  texture { pigment { color rgb <0.8, 0.8, 0.8> } finish { specular 0.4 roughness 0.05 } } }
mesh { triangle { <-1.5,0.2,0>, <-0.5,1.5,0>, <0.5,0.2,0> } texture { pigment { color rgb <0.9,0.2,0.2> } finish { phong 0.7 phong_size 30 brilliance 1.5 } } no_shadow }
#declare T = mesh { smooth_triangle { <0,0,0>, <0,0,-1>, <1,1,0>, <-0.5,0.5,-0.7>, <2,0,0>, <0.3,0.2,-1> } texture { pigment { color rgb <0.2,0.9,0.3> } } }
object { T translate <0.5, 0.3, -0.5> }
object { T scale <1, 0.5, 1> rotate <0, 40, 0> translate <-2, 0.2, 1> no_shadow }

// Demo: three gems. One octahedron mesh2 with a texture_list (a colour per face pair) is
// declared once and placed with scale, rotate, translate and a shear matrix; they stand on
// a mesh { } floor and in front of a union of plain triangles.
// 3 x 8 + floor 2 + backdrop 2 = 28 triangles. Written for POV-Ray 3.7.
#version 3.7;
#include "colors.inc"
global_settings { assumed_gamma 1.0 ambient_light rgb <0.8, 0.85, 1> }
camera { perspective location <0, 2.2, -6.5> look_at <0, 0.9, 0> right x*16/9 angle 55 }
light_source { <-4, 7, -5> color White }
light_source { <5, 4, -3> color rgb <0.4, 0.35, 0.3> fade_distance 6 fade_power 1 }
background { color MidnightBlue }

#declare Gem = mesh2 {
  vertex_vectors { 6, <1, 0, 0>, <-1, 0, 0>, <0, 1.4, 0>, <0, -1.4, 0>, <0, 0, 1>, <0, 0, -1> }
  texture_list { 4,
    texture { pigment { color Red } finish { phong 0.8 phong_size 60 } }
    texture { pigment { color Orange } finish { phong 0.8 phong_size 60 } }
    texture { pigment { color Gold } finish { phong 0.8 phong_size 60 } }
    texture { pigment { color rgb <0.9, 0.1, 0.4> } finish { phong 0.8 phong_size 60 } }
  }
  face_indices { 8,
    <0, 2, 4>, 0, <2, 1, 4>, 1, <1, 3, 4>, 2, <3, 0, 4>, 3,
    <2, 0, 5>, 1, <1, 2, 5>, 2, <3, 1, 5>, 3, <0, 3, 5>, 0 }
}
object { Gem scale 0.6 rotate y*20 translate <-2.2, 0.84, 0.5> }
object { Gem scale <0.8, 0.9, 0.8> rotate <0, 45, 10> translate <0, 1.26, 0> }
object { Gem scale 0.5 matrix <1, 0, 0, 0.35, 1, 0, 0, 0, 1, 2.1, 0.7, -0.4> }

mesh {
  triangle { <-8, 0, -8>, <8, 0, -8>, <8, 0, 8> }
  triangle { <-8, 0, -8>, <8, 0, 8>, <-8, 0, 8> }
  texture { pigment { color Gray60 } finish { diffuse 0.75 } }
}
union {
  triangle { <-8, 0, 0>, <8, 0, 0>, <8, 6, 0> }
  triangle { <-8, 0, 0>, <8, 6, 0>, <-8, 6, 0> }
  texture { pigment { color rgb <0.3, 0.32, 0.4> } }
  translate z*4
}

// Contact shadows at millimetre scale: boxes (meshes) resting on a ground mesh and
// hovering 0.2 mm, 0.5 mm and 3 mm above it, lit from low. POV-Ray takes each mesh's
// nearest hit along a shadow ray and then applies the 1e-3 window to it: where a box's
// nearest hit is within 1 mm of the ground point, the box casts no shadow there.
#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0.02, 0.09, -0.16> look_at <0.02, 0, 0.01> angle 45 }
light_source { <-0.6, 0.25, 0.4> color rgb 1 }
background { color rgb <0.1, 0.1, 0.1> }
#declare Box = mesh {
  triangle { <0,0,0>, <1,0,0>, <1,1,0> } triangle { <0,0,0>, <1,1,0>, <0,1,0> }
  triangle { <0,0,1>, <1,1,1>, <1,0,1> } triangle { <0,0,1>, <0,1,1>, <1,1,1> }
  triangle { <0,0,0>, <0,1,1>, <0,0,1> } triangle { <0,0,0>, <0,1,0>, <0,1,1> }
  triangle { <1,0,0>, <1,0,1>, <1,1,1> } triangle { <1,0,0>, <1,1,1>, <1,1,0> }
  triangle { <0,1,0>, <1,1,1>, <0,1,1> } triangle { <0,1,0>, <1,1,0>, <1,1,1> }
  triangle { <0,0,0>, <0,0,1>, <1,0,1> } triangle { <0,0,0>, <1,0,1>, <1,0,0> }
}
mesh2 {
  vertex_vectors { 4, <-0.2, 0, -0.2>, <0.3, 0, -0.2>, <0.3, 0, 0.3>, <-0.2, 0, 0.3> }
  face_indices { 2, <0, 1, 2>, <0, 2, 3> }
  pigment { color rgb <0.7, 0.7, 0.7> }
}
object { Box scale 0.02 translate <-0.04, 0, 0> pigment { color rgb <0.9, 0.3, 0.2> } }
object { Box scale 0.02 translate <-0.01, 0.0002, 0.02> pigment { color rgb <0.2, 0.8, 0.3> } }
object { Box scale 0.02 translate <0.02, 0.0005, -0.01> pigment { color rgb <0.2, 0.4, 0.9> } }
object { Box scale 0.02 translate <0.05, 0.003, 0.015> pigment { color rgb <0.9, 0.8, 0.2> } }

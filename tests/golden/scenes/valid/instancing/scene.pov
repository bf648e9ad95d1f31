#version 3.7;
global_settings { assumed_gamma 1.0 }
// one declared mesh2, placed twice: the mesh is shared, the transforms compose in order
#declare M = mesh2 {
  vertex_vectors { 3, <0, 0, 0>, <1, 0, 0>, <0, 1, 0> }
  face_indices { 1, <0, 1, 2> }
  texture { pigment { rgb 0.5 } }
  scale 2
}
#declare Unused = mesh2 { vertex_vectors { 3, <0, 0, 0>, <1, 0, 0>, <0, 1, 0> } face_indices { 1, <0, 1, 2> } }
object { M rotate <90, 0, 0> translate <0, 1, 0> }
object { M translate 5 texture { pigment { rgb <1, 0, 0> } } }
mesh2 { vertex_vectors { 3, <0, 0, 0>, <1, 0, 0>, <0, 1, 0> } face_indices { 1, <0, 1, 2> }
  matrix <1, 0, 0, 0.5, 1, 0, 0, 0, 1, 1, 2, 3> }

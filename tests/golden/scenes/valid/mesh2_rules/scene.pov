#version 3.7;
global_settings { assumed_gamma 1.0 }
// mesh2: normals normalized; a zero normal becomes <1,0,0> with a warning; equal normals
// (to 1e-10 squared) make a face flat; an exactly degenerate face is kept but never hit;
// normal_indices; uv data ignored; per-face textures from texture_list
mesh2 {
  vertex_vectors { 5, <0, 0, 0>, <1, 0, 0>, <0, 1, 0>, <1, 1, 0>, <2, 2, 0> }
  normal_vectors { 4, <0, 0, 2>, <0, 0, 0>, <0, 1e-6, 1>, <1, 1, 1> }
  uv_vectors { 2, <0, 0>, <1, 1> }
  texture_list { 2, texture { pigment { rgb 1 } }, texture { pigment { rgb <0, 0, 1> } finish { phong 1 } } }
  face_indices { 4, <0, 1, 2>, 1, <1, 3, 2>, <0, 3, 4>, 0, 0, 0, <1, 2, 3> 0 }
  normal_indices { 4, <0, 0, 2>, <0, 3, 1>, <0, 0, 0>, <3, 3, 3> }
  uv_indices { 4, <0, 1, 1>, <0, 1, 1>, <0, 1, 1>, <0, 1, 1> }
  texture { pigment { rgb 0.5 } }
}

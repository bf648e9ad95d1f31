#version 3.7;
global_settings { assumed_gamma 1.0 }
// #include may stand anywhere: here it supplies a mesh2's vertices and a texture
#include "shared_tex.inc"
mesh2 {
  vertex_vectors {
    #include "verts.inc"
  }
  face_indices { 2, <0, 1, 2>, <0, 2, 3> }
  texture { Shared }
}

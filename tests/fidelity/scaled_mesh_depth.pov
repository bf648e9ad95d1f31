// DEPTH_TOLERANCE in the mesh's own space: a unit square scaled by 1e5, seen from 0.05
// above. Hits nearer than 1e-6 in object space (world 0.1 here) do not count, so the
// bottom of the image shows background where the near part of the square would be.
#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 0.05, 0> look_at <0, 0, 0.1> angle 70 }
light_source { <3, 10, 2> color rgb 1 }
background { color rgb <0.2, 0.2, 0.5> }
mesh2 {
  vertex_vectors { 4, <-0.5, 0, -0.5>, <0.5, 0, -0.5>, <0.5, 0, 0.5>, <-0.5, 0, 0.5> }
  face_indices { 2, <0, 1, 2>, <0, 2, 3> }
  pigment { color rgb <0.8, 0.6, 0.3> }
  scale 1e5
}

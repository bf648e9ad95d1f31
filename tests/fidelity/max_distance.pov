// MAX_DISTANCE: POV-Ray drops triangle hits farther than 1e7 in the triangle's own space.
// The wall at z = 2e7 (a mesh2, and a plain triangle) is not drawn: background shows;
// the wall at z = 5e6 is. A small mesh near the camera casts a shadow on nothing here.
#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 0, 0> look_at <0, 0, 1> angle 60 }
light_source { <0, 1e6, -1e6> color rgb 1 }
background { color rgb <0.1, 0.1, 0.3> }
mesh2 {
  vertex_vectors { 4, <-3e7, -3e7, 2e7>, <3e7, -3e7, 2e7>, <3e7, 3e7, 2e7>, <-3e7, 3e7, 2e7> }
  face_indices { 2, <0, 1, 2>, <0, 2, 3> }
  pigment { color rgb <1, 0, 0> }
}
triangle { <-3e7, -3e7, 2.5e7>, <3e7, -3e7, 2.5e7>, <0, 3e7, 2.5e7> pigment { color rgb <0, 1, 0> } }
mesh2 {
  vertex_vectors { 4, <2e5, -3e6, 5e6>, <4e6, -3e6, 5e6>, <4e6, 3e6, 5e6>, <2e5, 3e6, 5e6> }
  face_indices { 2, <0, 1, 2>, <0, 2, 3> }
  pigment { color rgb <0.9, 0.9, 0.2> }
}
mesh2 {
  vertex_vectors { 3, <-0.6, -0.3, 3>, <-0.1, -0.3, 3>, <-0.35, 0.3, 3> }
  face_indices { 1, <0, 1, 2> }
  pigment { color rgb 1 }
}

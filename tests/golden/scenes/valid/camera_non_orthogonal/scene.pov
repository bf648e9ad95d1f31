#version 3.7;
global_settings { assumed_gamma 1.0 }
// without look_at, sky does nothing and non-orthogonal vectors are kept
camera { location <0, 0, -5> up <0.2, 1, 0.1> direction <0.1, 0, 2> sky <1, 0, 0> }
triangle { <-1, 0, 3>, <1, 0, 3>, <0, 1, 3> }

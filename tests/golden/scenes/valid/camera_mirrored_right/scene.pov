#version 3.7;
global_settings { assumed_gamma 1.0 }
// right -x*4/3 with look_at mirrors the image: the handedness test flips right
camera { location <3, 4, -6> right -x*4/3 look_at <0, 0.5, 0> }
triangle { <-1, 0, 3>, <1, 0, 3>, <0, 1, 3> }

#version 3.7;
global_settings { assumed_gamma 1.0 }
// the same camera as test scene A, modifiers written in reverse: POV-Ray's order is fixed
camera { angle 50 right x*4/3 look_at <0, 0.5, 0> location <3, 4, -6> perspective }
triangle { <-1, 0, 3>, <1, 0, 3>, <0, 1, 3> }

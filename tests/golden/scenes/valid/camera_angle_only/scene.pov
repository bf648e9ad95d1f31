#version 3.7;
global_settings { assumed_gamma 1.0 }
// angle without look_at: direction = |right| / (2 tan 45) along z
camera { location <0, 1, -4> angle 90 }
triangle { <-1, 0, 3>, <1, 0, 3>, <0, 1, 3> }

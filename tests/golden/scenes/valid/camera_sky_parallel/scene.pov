#version 3.7;
global_settings { assumed_gamma 1.0 }
// looking along sky: the right vector is kept, with a warning
camera { location <0, -5, 3> look_at <0, 10, 3> }
triangle { <-1, 0, 3>, <1, 0, 3>, <0, 1, 3> }

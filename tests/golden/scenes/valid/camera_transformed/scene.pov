#version 3.7;
global_settings { assumed_gamma 1.0 }
// camera transforms apply last, in written order, after look_at
camera { location <0, 0, -5> look_at <0, 0, 0> rotate y*90 translate <1, 2, 3> }
triangle { <-1, 0, 3>, <1, 0, 3>, <0, 1, 3> }

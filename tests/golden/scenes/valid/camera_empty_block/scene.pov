#version 3.7;
global_settings { assumed_gamma 1.0 }
// camera {} gives POV-Ray's starting values, right <1.33,0,0> included
camera { }
triangle { <-1, 0, 3>, <1, 0, 3>, <0, 1, 3> }

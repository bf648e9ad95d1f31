#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { angle <1, 2, 3> }

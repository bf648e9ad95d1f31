#version 3.7;
global_settings { assumed_gamma 1.0 }
background { color rgbf <1, 1, 1, 0.5> }

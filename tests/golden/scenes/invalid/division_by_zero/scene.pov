#version 3.7;
global_settings { assumed_gamma 1.0 }
#declare A = 2;
#declare B = 1 / (A - 2);

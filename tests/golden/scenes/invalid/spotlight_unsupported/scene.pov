#version 3.7;
global_settings { assumed_gamma 1.0 }
light_source { <0,10,0> color rgb 1 spotlight point_at <0,0,0> }

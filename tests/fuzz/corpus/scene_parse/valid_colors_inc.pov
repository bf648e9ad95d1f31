#version 3.7;
global_settings { assumed_gamma 1.0 }
#include "colors.inc"
background { color SkyBlue }
light_source { <0, 10, -10> color White }
light_source { <0, 10, 10> color Red * 0.5 + Blue * 0.25 }
triangle { <-1, 0, 3>, <1, 0, 3>, <0, 1, 3> pigment { Gray50 } }

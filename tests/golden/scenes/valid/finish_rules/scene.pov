#version 3.7;
global_settings { assumed_gamma 1.0 }
// roughness 0 warns and stores 0; ambient as a colour; scale 0 becomes 1 with a warning;
// transforms inside a texture are read and have no effect on a plain colour
triangle { <0, 0, 0>, <1, 0, 0>, <0, 1, 0>
  texture { pigment { rgb 1 scale 3 } finish { ambient rgb <0.1, 0.2, 0.3> roughness 0 } rotate y*30 }
  scale <2, 0, 1> }

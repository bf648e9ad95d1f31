#version 3.7;
global_settings { assumed_gamma 1.0 }
union {
  triangle { <0,0,0>, <1,0,0>, <0,1,0> }
  isosurface { function { x } }
}

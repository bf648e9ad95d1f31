#version 3.7;
global_settings { assumed_gamma 1.0 }
camera {
  location <0, 1, -5>
  angle 180
}

// no #version (warning); assumed_gamma twice (warning, the second ignored); a light
// without a colour is black; light transforms; fade; shadowless; ambient_light as a float
global_settings { assumed_gamma 1.0 ambient_light 0.5 assumed_gamma 2.2 }
light_source { <1, 2, 3> }
light_source { <0, 0, 0> color rgb <1, 2, 3> translate <1, 0, 0> rotate y*90 fade_distance 4 fade_power 1 shadowless }
background { rgb <0.1, 0.2, 0.3> }
triangle { <-1, 0, 3>, <1, 0, 3>, <0, 1, 3> }

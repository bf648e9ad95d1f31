// A standalone smooth_triangle whose normals straddle its plane (and one with a zero
// normal) is dropped by POV-Ray with a warning; the flat triangle behind shows through.
#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 0.75, -3> look_at <0, 0.75, 2> }
light_source { <1, 3, -4> color rgb 1 }
triangle { <-3, -1, 4>, <3, -1, 4>, <0, 3, 4> pigment { color rgb <0.2, 0.4, 0.9> } }
smooth_triangle { <-1,0,2>,<0,0,-1>, <1,0,2>,<0,0,1>, <0,1.5,2>,<0,0,-1> texture{pigment{color rgb 1}} }
smooth_triangle { <1,0,1>,<0,0,0>, <2,0,1>,<0,0,-1>, <1.5,1,1>,<0,0,-1> texture{pigment{color rgb <1,0,0>}} }
smooth_triangle { <-2,0,1>,<0,0,-1>, <-1,0,1>,<0.2,0,-1>, <-1.5,1,1>,<0,0.1,-1> texture{pigment{color rgb <0,1,0>}} }

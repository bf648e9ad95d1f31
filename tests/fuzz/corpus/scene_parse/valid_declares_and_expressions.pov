#version 3.7;
global_settings { assumed_gamma 1.0 }
// floats, vectors, functions, component access and declared textures
#declare Half = 1/2;
#declare V = <1, 2, 3> * Half + x;
#declare W = vcross(x, y) + <V.x, V.y, V.z> - 2 * -y;
#declare F = max(1, 2, sqrt(16)) + min(3, abs(-2)) + pow(2, 3) + int(-2.7) + mod(7, 3);
#declare G = degrees(pi) + radians(180) + sin(0) + cos(0) + atan2(1, 1) + vlength(<3, 4, 0>);
#declare C = rgb <0.2, 0.4, 0.6> * 2;
#declare P = pigment { C }
#declare Fi = finish { ambient 0.2 diffuse 0.5 phong 0.3 phong_size 20 specular 0.4 roughness 0.1 brilliance 2 }
#declare Tx = texture { pigment { P } finish { Fi } }
#declare Tx2 = texture { Tx finish { Fi diffuse 0.9 } }
light_source { V color C }
light_source { W color rgb <F, G, 0> }
triangle { <0, 0, 0>, <1, 0, 0>, <0, 1, 0> texture { Tx } }
triangle { <0, 0, 1>, <1, 0, 1>, <0, 1, 1> texture { Tx2 } }
triangle { <0, 0, 2>, <1, 0, 2>, <0, 1, 2> pigment { color red 1 green 0.5 } finish { Fi } }

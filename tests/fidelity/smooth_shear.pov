// Standalone smooth triangles through a shearing matrix and a rotation: POV-Ray takes
// their vertex normals through the inverse transpose without renormalizing them (only a
// scale renormalizes), so the interpolation mixes normals of different lengths.
#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 0.4, -3> look_at <0, 0.2, 0> angle 50 }
light_source { <2, 4, -3> color rgb 1 }
background { color rgb <0.1, 0.1, 0.2> }
#declare Fin = finish { ambient 0.1 diffuse 0.8 phong 0.6 phong_size 20 }
smooth_triangle { <-1.2, -0.6, 0>, <-0.6, 0.3, -1>, <0.2, -0.6, 0>, <0.5, 0.1, -1>,
                  <-0.5, 0.8, 0>, <0, 0.9, -0.4>
                  pigment { color rgb <0.9, 0.5, 0.3> } finish { Fin }
                  matrix <1, 0, 0, 1.5, 1, 0, 0, 0, 1, -0.6, 0, 0> }
smooth_triangle { <0, -0.6, 0>, <0.7, -0.2, -1>, <1.2, -0.6, 0>, <-0.4, 0.5, -1>,
                  <0.6, 0.8, 0>, <0.1, -0.6, -1>
                  pigment { color rgb <0.3, 0.6, 0.9> } finish { Fin }
                  rotate <20, -30, 15> scale <1, 1.3, 1> translate <0.3, 0, 0.2> }

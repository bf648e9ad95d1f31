#version 3.7;
global_settings { assumed_gamma 1.0 }
// plain triangles are stored in double, transformed at once; a degenerate one warns and
// is dropped; a smooth_triangle whose normals are not all on one side of its plane too
triangle { <0, 0, 0>, <1, 0, 0>, <2, 0, 0> }
smooth_triangle { <0, 0, 0>, <0, 0, 1>, <1, 0, 0>, <0, 0, 1>, <0, 1, 0>, <0, 0, -1> }
smooth_triangle { <0, 0, 0>, <0, 0, -2>, <1, 0, 0>, <0.1, 0, -1>, <0, 1, 0>, <0, 0.1, -1>
  scale <1, 2, 1> rotate z*30 translate <0.1, 0.2, 0.3> }
triangle { <0.1, 0.2, 0.3>, <1.1, 0.2, 0.3>, <0.1, 1.2, 0.3> matrix <1, 0, 0, 0.3, 1, 0, 0, 0, 1, 0, -1.2, 8> }

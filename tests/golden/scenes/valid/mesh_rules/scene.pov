#version 3.7;
global_settings { assumed_gamma 1.0 }
// mesh{}: exactly degenerate triangles dropped; zero normal -> <1,0,0> with a warning;
// equal normals -> flat; normals normalized; per-triangle texture { Name }
#declare Red = texture { pigment { rgb <1, 0, 0> } }
mesh {
  triangle { <0, 0, 0>, <1, 0, 0>, <2, 0, 0> }
  triangle { <0, 0, 0>, <1, 0, 0>, <0, 1, 0> texture { Red } }
  smooth_triangle { <0, 0, 1>, <0, 0, 2>, <1, 0, 1>, <0, 0, 4>, <0, 1, 1>, <0, 0, 1> }
  smooth_triangle { <0, 0, 2>, <0, 0, 0>, <1, 0, 2>, <0, 1, 1>, <0, 1, 2>, <1, 0, 0> }
  triangle { <5, 5, 5>, <5, 5, 5>, <6, 6, 6> }
  texture { pigment { rgb <0, 1, 0> } }
}

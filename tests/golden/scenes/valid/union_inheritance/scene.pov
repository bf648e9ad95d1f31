#version 3.7;
global_settings { assumed_gamma 1.0 }
// a union passes transforms, texture and no_shadow to its children; a child's own texture
// wins; nested unions; object { U ... } of a declared union
#declare U = union {
  triangle { <0, 0, 0>, <1, 0, 0>, <0, 1, 0> }
  triangle { <0, 0, 1>, <1, 0, 1>, <0, 1, 1> pigment { rgb <1, 0, 0> } }
  union {
    triangle { <0, 0, 2>, <1, 0, 2>, <0, 1, 2> }
    triangle { <0, 0, 3>, <1, 0, 3>, <0, 1, 3> }
    pigment { rgb <0, 1, 0> }
  }
  translate x
}
object { U pigment { rgb <0, 0, 1> } no_shadow scale 2 }
object { U }

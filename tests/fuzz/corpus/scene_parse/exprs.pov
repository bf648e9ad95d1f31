#declare A = <1,2,3>;
#local B = A.x * -(2 + sqrt(4)) / max(1, 2, 3);
light_source { A + B color rgb A/3 }
/* a /* nested */ comment */
#include "colors.inc"
background { White * 0.5 }

// #local names stay in this file; #declare ones are global
#local Base = pigment { rgb <0.2, 0.3, 0.4> }
#declare Shared = texture { pigment { Base } finish { ambient 0.3 } }

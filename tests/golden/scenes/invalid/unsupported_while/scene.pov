#version 3.7;
global_settings { assumed_gamma 1.0 }
#declare I = 0;
#while (I < 3)
#end

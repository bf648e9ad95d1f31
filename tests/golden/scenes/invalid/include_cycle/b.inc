// b includes the scene again
#include "scene.pov"

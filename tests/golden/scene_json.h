/* Test-only JSON dump of a parsed scene (jansson), for golden files. */
#ifndef BO_TEST_SCENE_JSON_H
#define BO_TEST_SCENE_JSON_H

#include <jansson.h>

#include "core/scene.h"
#include "scenes/scene_parse.h"

/* The whole model plus the resolved camera and the warnings; NULL on allocation failure. */
json_t *scene_test_to_json(const scene *s, const scene_warnings *w);

#endif

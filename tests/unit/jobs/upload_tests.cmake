# Tests of scene_store and sha256.

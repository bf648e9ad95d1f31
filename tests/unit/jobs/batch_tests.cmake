# Tests of batches.

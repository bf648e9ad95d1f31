# Batches (owned by the batch work).

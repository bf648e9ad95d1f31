# Uploaded scenes and SHA-256 (owned by the upload work).

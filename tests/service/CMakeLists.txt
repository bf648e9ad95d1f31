# Integration tests against a real bvhoptd (owned by the service test work).

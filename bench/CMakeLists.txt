# Benchmarks are scripts driving the bvhopt CLI; see bench/README.md.

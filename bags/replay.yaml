# Node configuration for replaying the sample bags in seconds rather than hours: the node's
# defaults (constant touchdown model, 1 Hz, 0.1 m/s / 2 deg thresholds) over the reduced test
# bed (tests/data/small_bed.yaml, 5184 spheres, settled bed committed). For the paper's bed use
# config/node.yaml (minutes per prediction).
predictor_config: ../tests/data/small_bed.yaml

# The node's rules (1 Hz, default thresholds) over the tiny landing: replay tests in seconds.
predictor_config: node_tiny.yaml

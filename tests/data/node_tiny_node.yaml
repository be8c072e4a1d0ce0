# The node as the tests run it: the tiny landing, discovery on this host only, and a high
# rate so that tests need not wait.
predictor_config: node_tiny.yaml
discovery_range: LOCALHOST
max_rate_hz: 20.0

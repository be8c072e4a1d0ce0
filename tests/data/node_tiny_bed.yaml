# The node's blown-bed path over the tiny landing: each DEM touchdown lands on the bed the sample
# descent's exhaust has blown so far (the Chang'e-4-like lander of the sample bags), seconds per
# run. No atlas: every due input goes to the DEM when it is free.
predictor_config: node_tiny.yaml
discovery_range: LOCALHOST
plume_config: ../../config/plume_change4.yaml
plume_with_bed: true

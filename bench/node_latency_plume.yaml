# The node as bench/node_latency.sh measures its plume path: bench/node_latency.yaml's atlas
# path (every input answered from the atlas, the DEM refining on the side) with the plume path
# of the shipped node configuration (the Chang'e-4-like lander, 4 x 4 ejecta launch points)
# answering the thrust at most twice a second.
predictor_config: ../config/paper_disc.yaml
atlas: ../data/atlas/paper_disc.atlas
refine_with_dem: true
discovery_range: LOCALHOST
max_rate_hz: 1000.0
thresholds:
  speed_mps: 0.0001
  angle_deg: 2.0
  attitude_deg: 2.0
plume_config: ../config/plume_change4.yaml
plume_rate_hz: 2.0

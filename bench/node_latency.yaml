# The node as bench/node_latency.sh measures it: the shipped atlas answering every input of a
# 100 Hz stream (a threshold below the stream's speed step, a rate limit above its rate).
# refine_with_dem: true also keeps the DEM busy (at nice 10) refining the latest touchdown, as
# the shipped configuration does.
predictor_config: ../config/paper_disc.yaml
atlas: ../data/atlas/paper_disc.atlas
refine_with_dem: true
discovery_range: LOCALHOST
max_rate_hz: 1000.0
thresholds:
  speed_mps: 0.0001
  angle_deg: 2.0
  attitude_deg: 2.0

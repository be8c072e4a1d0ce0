# The node's rules (1 Hz, default thresholds) over the tiny landing, answering from an atlas
# that spans the sample descents (no DEM refinement), so that what it publishes for a played bag
# follows from the bag's clock alone: the simulated-time test.
predictor_config: node_tiny.yaml
discovery_range: LOCALHOST
atlas: atlas_tiny_descent.atlas
refine_with_dem: false
# The plume path over the sample descents' lander (their thrust is its weight's).
plume_config: ../../config/plume_change4.yaml

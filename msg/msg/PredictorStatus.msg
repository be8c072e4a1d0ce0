# What the predictor is doing about a touchdown when it has no valid answer for it: an input
# refused, a DEM run started, a prediction failed. Published on /dust/status (reliable,
# volatile, keep last 10); valid answers go to /dust/prediction only. Added in version 3 of the
# contract (msg/README.md).
uint8 REJECTED_INPUT=1
uint8 FAILED=2
uint8 PREDICTING=3
std_msgs/Header header                    # stamp: of the input concerned (for a run, the newest input used); frame_id: surface frame
uint8 status                              # REJECTED_INPUT, FAILED or PREDICTING
string kind                               # what kind of refusal or failure, a snake_case token (stamp_in_future, unknown_frame, prediction_failed, ...); dem_run for PREDICTING
string message                            # in words, naming the input and the values concerned
geometry_msgs/Vector3 touchdown_velocity  # m/s, surface frame: the velocity concerned (as received for a refusal, as used for a run)
geometry_msgs/Quaternion attitude         # the attitude concerned (as received for a refusal, as used for a run)

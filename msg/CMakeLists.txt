cmake_minimum_required(VERSION 3.8)
project(lunar_dust_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/HeightHistogram.msg"
  "msg/DustPrediction.msg"
  "msg/PredictorStatus.msg"
  "msg/PlumePrediction.msg"
  "msg/CraterPrediction.msg"
  "srv/Predict.srv"
  "action/PredictTouchdown.action"
  DEPENDENCIES std_msgs geometry_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

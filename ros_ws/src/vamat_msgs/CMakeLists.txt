cmake_minimum_required(VERSION 3.8)
project(vamat_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)
find_package(shape_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/AdaptiveStep.msg"
  "msg/AudioClip.msg"
  "msg/EpisodeEvent.msg"
  "msg/InterestPoints.msg"
  "msg/MaterialDecision.msg"
  "msg/MaterialLabel.msg"
  "msg/MaterialPosterior.msg"
  "msg/MaterialVote.msg"
  "msg/ObjectInfo.msg"
  "msg/Sample.msg"
  "msg/Viewpoints.msg"
  "srv/CaptureView.srv"
  "srv/ImpactProbe.srv"
  "srv/ListObjects.srv"
  "srv/LoadObject.srv"
  "srv/PlanSampling.srv"
  "srv/TactileProbe.srv"
  DEPENDENCIES std_msgs geometry_msgs sensor_msgs shape_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

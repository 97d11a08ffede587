cmake_minimum_required(VERSION 3.8)
project(gargaml_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Observation.msg"
  "msg/GripperCommand.msg"
  "msg/Transition.msg"
  "msg/EpisodeResult.msg"
  "msg/TrainingStatus.msg"
  "msg/GripperCommandArray.msg"
  "msg/ObservationArray.msg"
  "msg/SimStatus.msg"
  "srv/SetTask.srv"
  "srv/Reset.srv"
  DEPENDENCIES std_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

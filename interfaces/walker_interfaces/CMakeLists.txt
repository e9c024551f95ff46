cmake_minimum_required(VERSION 3.16)
project(walker_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)

set(msg_files
  "msg/WalkerState.msg" "msg/WalkerPhase.msg" "msg/WalkerPlan.msg" "msg/EnergyStatus.msg"
  "msg/StepSummary.msg" "msg/TrialInfo.msg")
set(srv_files "srv/Push.srv" "srv/SetTargetSpeed.srv")
rosidl_generate_interfaces(${PROJECT_NAME} ${msg_files} ${srv_files} DEPENDENCIES builtin_interfaces)

# Built against the ROS 2 PyPI wheels, the *__rosidl_generator_py targets of the dependencies carry the
# wheel builder's Python include path (/opt/python/...), which does not exist here: point those at this
# interpreter's Python and NumPy headers. On a full ROS install the paths exist and are left as they are.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
get_property(_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_target IN LISTS _imported)
  if(_target MATCHES "__rosidl_generator_py$")
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    foreach(_dir IN LISTS _dirs)
      if(NOT EXISTS "${_dir}")
        set_target_properties(${_target} PROPERTIES
          INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
        break()
      endif()
    endforeach()
  endif()
endforeach()

ament_package()

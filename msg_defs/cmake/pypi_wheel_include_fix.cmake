# pypi_wheel_include_fix.cmake
#
# WORKAROUND FOR ROS 2 INSTALLED FROM PyPI WHEELS (ros-jazzy-*) ONLY.
#
# The wheels' exported CMake targets `<pkg>::<pkg>__rosidl_generator_py` carry
# INTERFACE_INCLUDE_DIRECTORIES from the manylinux machine that built them, e.g.
#   /opt/python/cp311-cp311/include/python3.11
#   /opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include
# Those directories do not exist on the user's machine, so CMake's generate step
# fails with "Imported target ... includes non-existent path".
#
# This file re-points such entries at this interpreter's Python and NumPy include
# directories. It touches an imported target ONLY when one of its include
# directories does not exist, so in a real ROS 2 install (apt, source build), where
# all paths exist, it changes nothing. It is included at the very end of
# CMakeLists.txt, after every find_package() and rosidl_generate_interfaces() ran.

function(_hump_fix_imported_includes dir)
  get_property(_targets DIRECTORY "${dir}" PROPERTY IMPORTED_TARGETS)
  foreach(_tgt IN LISTS _targets)
    get_target_property(_incs ${_tgt} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _incs)
      continue()
    endif()
    set(_new "")
    set(_changed FALSE)
    foreach(_inc IN LISTS _incs)
      if(_inc MATCHES "^\\$<" OR EXISTS "${_inc}")
        # Generator expressions and existing paths are kept as they are.
        list(APPEND _new "${_inc}")
      elseif(_inc MATCHES "numpy")
        list(APPEND _new ${Python3_NumPy_INCLUDE_DIRS})
        set(_changed TRUE)
      elseif(_inc MATCHES "python3")
        list(APPEND _new ${Python3_INCLUDE_DIRS})
        set(_changed TRUE)
      else()
        # Not a Python path we know how to replace: keep it, CMake reports it.
        list(APPEND _new "${_inc}")
      endif()
    endforeach()
    if(_changed)
      list(REMOVE_DUPLICATES _new)
      message(STATUS
        "hump_predictor_msgs: PyPI-wheel workaround: re-pointed missing include "
        "directories of imported target ${_tgt} at this Python/NumPy")
      set_target_properties(${_tgt} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_new}")
    endif()
  endforeach()
endfunction()

# Only look when some imported target really has a missing Python include path;
# Python3 (with NumPy) is then located exactly as rosidl_generator_py does.
set(_hump_need_fix FALSE)
get_property(_hump_targets DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
foreach(_tgt IN LISTS _hump_targets)
  get_target_property(_incs ${_tgt} INTERFACE_INCLUDE_DIRECTORIES)
  foreach(_inc IN LISTS _incs)
    if(_inc AND NOT _inc MATCHES "^\\$<" AND NOT EXISTS "${_inc}")
      set(_hump_need_fix TRUE)
    endif()
  endforeach()
endforeach()

if(_hump_need_fix)
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
  _hump_fix_imported_includes("${CMAKE_CURRENT_SOURCE_DIR}")
endif()

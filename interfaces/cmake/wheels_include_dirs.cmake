# Included by scripts/ros_env.sh's build of an interface package from the ROS 2 PyPI wheels
# (CMAKE_PROJECT_INCLUDE).  The wheels' exported CMake targets name the Python and numpy
# include directories of the machine that built them (/opt/python/cp311-cp311/...); this
# points every such directory that does not exist here at this interpreter's
# (ACO_PYTHON_INCLUDE, ACO_NUMPY_INCLUDE), once the package's CMakeLists.txt has found its
# dependencies and before CMake checks the targets.
function(aco_point_include_dirs_here)
  get_property(targets DIRECTORY "${CMAKE_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  foreach(target IN LISTS targets)
    get_target_property(dirs ${target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT dirs)
      continue()
    endif()
    set(fixed "")
    set(changed FALSE)
    foreach(dir IN LISTS dirs)
      if(NOT dir MATCHES "^\\$<" AND NOT EXISTS "${dir}")
        if(dir MATCHES "/numpy/_core/include$|/numpy/core/include$")
          set(dir "${ACO_NUMPY_INCLUDE}")
          set(changed TRUE)
        elseif(dir MATCHES "/include/python3\\.[0-9]+$")
          set(dir "${ACO_PYTHON_INCLUDE}")
          set(changed TRUE)
        endif()
      endif()
      list(APPEND fixed "${dir}")
    endforeach()
    if(changed)
      set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${fixed}")
    endif()
  endforeach()
endfunction()

cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL aco_point_include_dirs_here)

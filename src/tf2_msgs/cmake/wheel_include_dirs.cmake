# The ROS 2 wheels on PyPI export CMake targets whose INTERFACE_INCLUDE_DIRECTORIES name
# the wheel build host's Python and NumPy headers (/opt/python/cp311-cp311/...). CMake
# refuses an imported target with a missing include directory, so every imported target
# of this directory gets those entries replaced by this machine's Python and NumPy
# include directories; existing directories are kept as they are. Nothing installed is
# modified: the fix lives in this build only.
function(myrmex_fix_wheel_include_dirs)
  get_property(targets DIRECTORY PROPERTY IMPORTED_TARGETS)
  foreach(target IN LISTS targets)
    get_target_property(dirs ${target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT dirs)
      continue()
    endif()
    set(fixed "")
    set(changed FALSE)
    foreach(dir IN LISTS dirs)
      if(dir MATCHES "^\\$<" OR EXISTS "${dir}")
        list(APPEND fixed "${dir}")
      elseif(dir MATCHES "/numpy/(_core/|core/)?include$")
        list(APPEND fixed ${Python3_NumPy_INCLUDE_DIRS})
        set(changed TRUE)
      elseif(dir MATCHES "/include/python3\\.[0-9]+$")
        list(APPEND fixed ${Python3_INCLUDE_DIRS})
        set(changed TRUE)
      else()
        message(FATAL_ERROR
          "imported target ${target} names the missing include directory ${dir}")
      endif()
    endforeach()
    if(changed)
      list(REMOVE_DUPLICATES fixed)
      set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${fixed}")
      message(STATUS "${target}: build-host include directories replaced by ${fixed}")
    endif()
  endforeach()
endfunction()

# skeleton: the 20-joint H-Anim skeleton, the actor configuration (.mocap), marker sets and the
# fitter (SYSTEM.md §5) that turns recognized models and free markers into a skeleton.

# The built-in marker sets, compiled in (a changed .toml reconfigures).
set(IRMOCAP_MARKER_SET_ENTRIES "")
foreach(name plug-in-gait plug-in-gait-sacr cmu-41 thesis-suit)
  set(file ${CMAKE_CURRENT_SOURCE_DIR}/markersets/${name}.toml)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${file})
  file(READ ${file} text)
  string(APPEND IRMOCAP_MARKER_SET_ENTRIES "    {\"${name}\", R\"irmocap_toml(${text})irmocap_toml\"},\n")
endforeach()
configure_file(internal/builtin_marker_sets.cc.in ${CMAKE_CURRENT_BINARY_DIR}/builtin_marker_sets.cc @ONLY)

irmocap_add_library(skeleton
  SOURCES skeleton.cc mocap_config.cc skeleton_queue.cc fitting_steps.cc skeleton_fitter.cc multi_actor_fitter.cc synthetic_actor.cc
          joint_rotations.cc initial_pose.cc marker_set.cc labelled_static.cc range_of_motion.cc mocap_parameters.cc
          ${CMAKE_CURRENT_BINARY_DIR}/builtin_marker_sets.cc
  PUBLIC_DEPS irmocap_geometry irmocap_track
  PRIVATE_DEPS tomlplusplus::tomlplusplus)

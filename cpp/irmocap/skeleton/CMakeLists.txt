# skeleton: the 20-joint H-Anim skeleton, the actor configuration (.mocap) and the fitter
# (SYSTEM.md §5) that turns recognized models and free markers into a skeleton.
irmocap_add_library(skeleton
  SOURCES skeleton.cc mocap_config.cc skeleton_queue.cc fitting_steps.cc skeleton_fitter.cc synthetic_actor.cc
          joint_rotations.cc initial_pose.cc
  PUBLIC_DEPS irmocap_geometry irmocap_track
  PRIVATE_DEPS tomlplusplus::tomlplusplus)

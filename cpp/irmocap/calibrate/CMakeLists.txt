# calibrate: intrinsics from board images, wand/single-marker extrinsics with bundle adjustment,
# the reference frame (L-frame, 4 points), quality reports and accuracy checks (SYSTEM.md §3).
# Ceres (Debian libceres-dev) is the optimizer; OpenCV gives the board detector, the essential
# matrix and PnP.
set(calibrate_intrinsics_sources calibration_board.cc board_renderer.cc intrinsics.cc image_files.cc)  # intrinsics: board images and calibration
set(calibrate_extrinsics_sources wand_recording.cc wand_simulation.cc bundle_adjustment.cc reference_frame.cc
    wand_association.cc extrinsics_initialization.cc calibration_report.cc wand_calibration.cc static_markers.cc
    accuracy_check.cc session_blobs.cc session_mask.cc pose_refinement.cc)  # extrinsics: wand sessions, bundle adjustment, reference frame, report
irmocap_add_library(calibrate
  SOURCES ${calibrate_intrinsics_sources} ${calibrate_extrinsics_sources}
  PUBLIC_DEPS irmocap_reconstruct irmocap_detect  # detect (and source): session folders, ImageView
  PRIVATE_DEPS Ceres::ceres opencv_core opencv_imgproc opencv_calib3d opencv_imgcodecs Eigen3::Eigen)

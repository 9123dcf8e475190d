# irmocap._core: the pybind11 extension (built by scikit-build-core: pip install .)
find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)
pybind11_add_module(_core MODULE
  module.cc camera.cc source.cc source_aravis.cc detect.cc reconstruct.cc track.cc skeleton.cc engine.cc io.cc calibrate.cc
  intrinsics.cc net.cc net_vmc.cc net_natnet.cc net_vrpn.cc record.cc marker_set.cc)
target_link_libraries(_core PRIVATE irmocap::irmocap)
target_compile_options(_core PRIVATE ${IRMOCAP_WARNING_FLAGS})
install(TARGETS _core LIBRARY DESTINATION .)

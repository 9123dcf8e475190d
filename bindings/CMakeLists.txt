# irmocap._core: the pybind11 extension (built by scikit-build-core: pip install .)
find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)
# In the order of the unity batches (6 files each, below), chosen so that the three take about
# equally long to compile: the heaviest files (calibrate, engine, skeleton) in different batches.
pybind11_add_module(_core MODULE
  calibrate.cc detect.cc io.cc source_aravis.cc net_natnet.cc module.cc
  engine.cc intrinsics.cc track.cc net_vrpn.cc record.cc marker_set.cc
  skeleton.cc net.cc source.cc camera.cc reconstruct.cc net_vmc.cc)
# The layers' objects themselves (not the layer libraries): the extension holds the whole engine,
# and a tree that also builds the shared layer libraries compiles each source once.
get_property(irmocap_layers GLOBAL PROPERTY IRMOCAP_LAYERS)
foreach(layer IN LISTS irmocap_layers)
  target_link_libraries(_core PRIVATE irmocap_${layer}_objects)
endforeach()
# Glue code: a unity build in batches of 6 parses pybind11 and our headers 3 times, not 18.
set_target_properties(_core PROPERTIES UNITY_BUILD ${IRMOCAP_UNITY_BUILD} UNITY_BUILD_BATCH_SIZE 6)
target_compile_options(_core PRIVATE ${IRMOCAP_WARNING_FLAGS})
install(TARGETS _core LIBRARY DESTINATION . COMPONENT python)

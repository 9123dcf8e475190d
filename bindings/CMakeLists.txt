# irmocap._core: the pybind11 extension (built by scikit-build-core: pip install .)
find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)
# The bindings are glue (argument conversion, dicts for Python); the engine's objects they link are
# built as everywhere else. Compiled at -O1 and without pybind11's default link-time optimization:
# on 2 cores their -O3 + LTO build took 85 s of CPU (19 s of it the link, which nothing could run
# beside at the end of a fresh build), -O1 75 s, while replaying a session through Session from
# Python takes the same 1.7 ms per frame either way and a small call (a camera's centre) 0.92
# instead of 0.83 us (BENCHMARKS.md, "First run").
set(CMAKE_INTERPROCEDURAL_OPTIMIZATION OFF)  # pybind11_add_module adds no -flto when this is set
# In the order of the unity batches (6 files each, below), chosen so that the three take about
# equally long to compile: the heaviest files (calibrate, engine, skeleton) in different batches.
pybind11_add_module(_core MODULE
  calibrate.cc detect.cc io.cc source_aravis.cc net_natnet.cc module.cc
  engine.cc intrinsics.cc track.cc net_vrpn.cc record.cc marker_set.cc
  skeleton.cc net.cc source.cc camera.cc reconstruct.cc net_vmc.cc
  calibrate_refine.cc dds.cc)
# The engine is linked in once the layers exist (irmocap_link_layer_objects, top-level CMakeLists).
# Glue code: a unity build in batches of 6 parses pybind11 and our headers 3 times, not 18.
set_target_properties(_core PROPERTIES UNITY_BUILD ${IRMOCAP_UNITY_BUILD} UNITY_BUILD_BATCH_SIZE 6)
target_compile_options(_core PRIVATE ${IRMOCAP_WARNING_FLAGS} -O1)
install(TARGETS _core LIBRARY DESTINATION . COMPONENT python)

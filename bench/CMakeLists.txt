# Benchmarks (IRMOCAP_BUILD_BENCH): plain C++ harnesses, no benchmark framework.
# Run them all and write BENCHMARKS.md with bench/run_benchmarks.py <build dir>.
function(irmocap_add_bench name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(irmocap_bench_${name} ${name}_bench.cc)
  target_link_libraries(irmocap_bench_${name} PRIVATE ${ARG_DEPS})
  target_compile_options(irmocap_bench_${name} PRIVATE ${IRMOCAP_WARNING_FLAGS})
endfunction()

# The OpenCV baselines: core + imgproc, privately and only here.
irmocap_add_bench(detect DEPS irmocap::detect irmocap::source opencv_core opencv_imgproc)
irmocap_add_bench(triangulate DEPS irmocap::reconstruct irmocap::source)
irmocap_add_bench(pipeline DEPS irmocap::irmocap)
irmocap_add_bench(track DEPS irmocap::track)
irmocap_add_bench(skeleton DEPS irmocap::skeleton)
irmocap_add_bench(raw_capture DEPS irmocap::irmocap)
irmocap_add_bench(stream_latency DEPS irmocap::irmocap)
target_include_directories(irmocap_bench_stream_latency PRIVATE ${OSCPACK_INCLUDE_DIR})
target_link_libraries(irmocap_bench_stream_latency PRIVATE ${OSCPACK_LIBRARY})
irmocap_add_bench(record DEPS irmocap::irmocap opencv_core opencv_imgproc opencv_imgcodecs)
# How well a wave round a ring of narrow overlaps determines the rig (issue 19; BENCHMARKS.md).
irmocap_add_bench(wand_ring DEPS irmocap::calibrate)
# The reconstruction alone on the pipeline bench's frames (detections captured once), and its outputs
# byte for byte (--dump) to show that a speed change leaves them as they were.
irmocap_add_bench(reconstruct DEPS irmocap::irmocap)
# A C subscriber of the solver's results for bench/dds_nodes.py (issue 18's latency to a subscriber).
if(IRMOCAP_WITH_DDS)
  irmocap_add_bench(dds_subscriber DEPS irmocap::dds CycloneDDS::ddsc)
  target_include_directories(irmocap_bench_dds_subscriber PRIVATE ${PROJECT_BINARY_DIR}/cpp/irmocap/dds)
endif()

# Fuzz targets: one per reader and packet parser (fuzz_<name>.cc defines LLVMFuzzerTestOneInput).
# IRMOCAP_FUZZ=ON (scripts/fuzz.sh, clang): linked with libFuzzer, ASan and UBSan, to fuzz.
# Otherwise (every build): linked with standalone_main.cc, and ctest (fuzz/<name>) replays
# corpus/<name>/ -- the seeds and every input a fuzzing run ever found -- so each stays a test.
# (IRMOCAP_FUZZ also instruments the libraries: scripts/fuzz.sh sets -fsanitize=fuzzer-no-link for all.)

function(irmocap_add_fuzz_target name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  set(target fuzz_${name})
  if(IRMOCAP_FUZZ)
    add_executable(${target} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${name}.cc)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  else()
    add_executable(${target} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${name}.cc ${CMAKE_CURRENT_SOURCE_DIR}/standalone_main.cc)
    target_compile_options(${target} PRIVATE ${IRMOCAP_WARNING_FLAGS})
    add_test(NAME fuzz/${name} COMMAND ${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  endif()
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${target} PRIVATE ${ARG_DEPS})
endfunction()

irmocap_add_fuzz_target(c3d DEPS irmocap::io)
irmocap_add_fuzz_target(trc DEPS irmocap::io)
irmocap_add_fuzz_target(csm DEPS irmocap::io)
irmocap_add_fuzz_target(raw DEPS irmocap::io)
irmocap_add_fuzz_target(rig DEPS irmocap::camera)
irmocap_add_fuzz_target(models DEPS irmocap::track)
irmocap_add_fuzz_target(mocap DEPS irmocap::skeleton)
irmocap_add_fuzz_target(session DEPS irmocap::source)
irmocap_add_fuzz_target(png DEPS irmocap::source)
irmocap_add_fuzz_target(natnet_request DEPS irmocap::net)
irmocap_add_fuzz_target(vrpn_messages DEPS irmocap::net)

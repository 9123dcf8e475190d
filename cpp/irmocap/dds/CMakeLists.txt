# Camera nodes and the solver's "dds:" source over Cyclone DDS (IRMOCAP_WITH_DDS). The IDL types
# are compiled to C by idlc at build time.
idlc_generate(TARGET irmocap_dds_types FILES ${CMAKE_CURRENT_SOURCE_DIR}/camera_frames.idl ${CMAKE_CURRENT_SOURCE_DIR}/ros2_types.idl
              WARNINGS no-implicit-extensibility)
get_target_property(dds_generated irmocap_dds_types INTERFACE_SOURCES)
set_source_files_properties(${dds_generated} PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
irmocap_add_library(dds
  SOURCES dds_source.cc camera_node.cc dds_entities.cc results_publisher.cc ${dds_generated}
  PUBLIC_DEPS irmocap_source irmocap_detect
  PRIVATE_DEPS CycloneDDS::ddsc
  PRIVATE_INCLUDE_DIRS ${CMAKE_CURRENT_BINARY_DIR})
add_dependencies(irmocap_dds_objects irmocap_dds_types_generate)
# The objects' compile options are C++ ones; the generated C file gets none of the warnings.
set_source_files_properties(${dds_generated} PROPERTIES COMPILE_OPTIONS "-w")
irmocap_add_source_schemes(dds HEADER irmocap/dds/dds_source.h FUNCTION RegisterDdsSourceScheme)

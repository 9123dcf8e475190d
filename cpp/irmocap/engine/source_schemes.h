#pragma once
// The source schemes of the engine and of every layer this build links (source_registry.h).
namespace irmocap {

// Registers every linked layer's source schemes (generated: linked_source_schemes.cc, from the
// irmocap_add_source_schemes() calls in the layers' CMakeLists.txt). Idempotent, thread-safe;
// OpenSource and Session call it.
void RegisterLinkedSourceSchemes();

// "synthetic[:cameras=2,width=640,...]": the simulator's actor walking in front of the thesis rig.
void RegisterSyntheticSourceScheme();

}  // namespace irmocap

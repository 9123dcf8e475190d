#pragma once
// What this CPU runs beyond the build's baseline (x86-64: SSE2), for the hot paths that pick an
// AVX or AVX2 loop at run time (the same results bit for bit, fewer instructions). Safe to call
// from static initialisers: the first call initialises the compiler's CPU model itself.

namespace irmocap {

bool CpuHasAvx();
bool CpuHasAvx2();

}  // namespace irmocap

// The vector levels the simulator's hot loops are compiled for; GCC's
// target_clones picks one at load time from the CPU.  Built with CMake's
// -DTAG_AVX512_CLONES=OFF the AVX-512 clone is left out, so a CPU with
// AVX-512 runs the AVX2 code: how that path is measured on such a machine
// (deploy/bench/bench_vector_levels.py).
#ifndef SERVICES_ENVSIM_MODEL_VECTOR_CLONES_H_
#define SERVICES_ENVSIM_MODEL_VECTOR_CLONES_H_

#ifdef TAG_NO_AVX512_CLONES
#define TAG_VECTOR_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define TAG_VECTOR_CLONES \
  __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#endif

#endif  // SERVICES_ENVSIM_MODEL_VECTOR_CLONES_H_

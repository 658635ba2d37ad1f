// Compiles a hot function twice, for the x86-64 baseline and for Haswell-class cores (AVX2 and
// FMA), and picks one at load time: the same binary runs everywhere and is ~15% faster where it can.
#ifndef POSEFAIR_CORE_CPU_DISPATCH_H_
#define POSEFAIR_CORE_CPU_DISPATCH_H_

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__linux__) && \
    !defined(POSEFAIR_NO_DISPATCH)
#define POSEFAIR_HOT_PATH __attribute__((target_clones("arch=haswell", "default")))
#else
#define POSEFAIR_HOT_PATH
#endif

#endif  // POSEFAIR_CORE_CPU_DISPATCH_H_

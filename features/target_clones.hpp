#pragma once
// SEQLOC_TARGET_CLONES("avx2", "default"): GCC/clang function multi-versioning (one copy
// per instruction set, chosen at load time by an ifunc resolver). Under ThreadSanitizer it
// is left out: TSan instruments the resolver, which the dynamic loader runs before TSan's
// runtime is set up, and the program crashes at start (seen with clang 14).
#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define SEQLOC_NO_TARGET_CLONES 1
#endif
#endif
#if defined(__SANITIZE_THREAD__)
#define SEQLOC_NO_TARGET_CLONES 1
#endif

#ifdef SEQLOC_NO_TARGET_CLONES
#define SEQLOC_TARGET_CLONES(...)
#else
#define SEQLOC_TARGET_CLONES(...) __attribute__((target_clones(__VA_ARGS__)))
#endif

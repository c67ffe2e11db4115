// SPDX-License-Identifier: MIT
// The allocation-counting hook (see alloc/allocation_counter.hpp). It counts at the level of
// malloc, so that what Eigen, OctoMap, FCL, Cyclone DDS, civetweb and the C++ library allocate
// is seen as well as our own operator new. Linked as an object library so that it always takes
// effect in the program that links it (glossyd, glossy, every test binary).
//
// Normal builds interpose the C allocation functions (malloc, calloc, realloc, reallocarray,
// free, aligned_alloc, posix_memalign, memalign, valloc, pvalloc), count, and forward to glibc's
// own implementations (__libc_malloc and friends); operator new and delete go through malloc and
// free, so each allocation is counted once. Sanitizer builds keep the sanitizer's allocator (it
// must own every block) and count through its malloc/free hooks instead, which see the same
// allocations.
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>

#include "alloc/allocation_counter.hpp"

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define GLOSSY_HOOK_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define GLOSSY_HOOK_SANITIZER 1
#endif
#endif

namespace counter = glossy::alloc::internal;

#ifdef GLOSSY_HOOK_SANITIZER

// Declared here: GCC ships no <sanitizer/allocator_interface.h>, but its libasan and libtsan
// export this function as clang's do.
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*,
                                                                             std::size_t),
                                                         void (*free_hook)(const volatile void*));

namespace {

void OnMalloc(const volatile void*, std::size_t size) { counter::RecordAllocation(size); }
void OnFree(const volatile void* p) {
  if (p != nullptr) counter::RecordDeallocation();
}

struct HookMarker {
  HookMarker() noexcept {
    if (__sanitizer_install_malloc_and_free_hooks(OnMalloc, OnFree) != 0) {
      counter::MarkHookInstalled();
    }
  }
} const g_marker;

}  // namespace

#else  // interpose malloc

#ifndef __GLIBC__
#error "the allocation hook forwards to glibc's __libc_malloc; port it for this C library"
#endif

extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void __libc_free(void* p);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void* __libc_valloc(std::size_t size);
void* __libc_pvalloc(std::size_t size);
}

namespace {

void* Counted(void* p, std::size_t size) noexcept {
  if (p != nullptr) counter::RecordAllocation(size);
  return p;
}

bool IsPowerOfTwo(std::size_t a) { return a != 0 && (a & (a - 1)) == 0; }

struct HookMarker {
  HookMarker() noexcept { counter::MarkHookInstalled(); }
} const g_marker;

}  // namespace

extern "C" {

void* malloc(std::size_t size) { return Counted(__libc_malloc(size), size); }

void* calloc(std::size_t count, std::size_t size) {
  return Counted(__libc_calloc(count, size), count * size);  // __libc_calloc checks the product
}

void* realloc(void* p, std::size_t size) {
  if (p == nullptr) return malloc(size);
  if (size == 0) {  // glibc frees and returns nullptr
    counter::RecordDeallocation();
    return __libc_realloc(p, 0);
  }
  void* q = __libc_realloc(p, size);
  if (q != nullptr) {
    // A reallocation is a new allocation and the release of the old block.
    counter::RecordDeallocation();
    counter::RecordAllocation(size);
  }
  return q;
}

void* reallocarray(void* p, std::size_t count, std::size_t size) {
  std::size_t bytes = 0;
  if (__builtin_mul_overflow(count, size, &bytes)) {
    errno = ENOMEM;
    return nullptr;
  }
  return realloc(p, bytes);
}

void free(void* p) {
  if (p == nullptr) return;
  counter::RecordDeallocation();
  __libc_free(p);
}

void* memalign(std::size_t alignment, std::size_t size) {
  return Counted(__libc_memalign(alignment, size), size);
}

void* aligned_alloc(std::size_t alignment, std::size_t size) {
  if (!IsPowerOfTwo(alignment)) {  // as glibc's own aligned_alloc (2.38)
    errno = EINVAL;
    return nullptr;
  }
  return Counted(__libc_memalign(alignment, size), size);
}

int posix_memalign(void** out, std::size_t alignment, std::size_t size) {
  if (!IsPowerOfTwo(alignment) || alignment % sizeof(void*) != 0) return EINVAL;
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = Counted(p, size);
  return 0;
}

void* valloc(std::size_t size) { return Counted(__libc_valloc(size), size); }
void* pvalloc(std::size_t size) { return Counted(__libc_pvalloc(size), size); }

}  // extern "C"

namespace {

void* AllocateOrNull(std::size_t size) noexcept { return std::malloc(size == 0 ? 1 : size); }

void* AllocateAlignedOrNull(std::size_t size, std::align_val_t align) noexcept {
  const auto a = static_cast<std::size_t>(align);
  if (size > SIZE_MAX - (a - 1)) return nullptr;  // rounding up would wrap
  const std::size_t rounded = ((size == 0 ? 1 : size) + a - 1) / a * a;
  return std::aligned_alloc(a, rounded);
}

template <class Allocate>
void* OrThrow(Allocate allocate) {
  for (;;) {
    if (void* p = allocate()) return p;
    std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) throw std::bad_alloc();
    handler();
  }
}

void Free(void* p) noexcept { std::free(p); }

}  // namespace

void* operator new(std::size_t size) {
  return OrThrow([&] { return AllocateOrNull(size); });
}
void* operator new[](std::size_t size) {
  return OrThrow([&] { return AllocateOrNull(size); });
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  return AllocateOrNull(size);
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  return AllocateOrNull(size);
}
void* operator new(std::size_t size, std::align_val_t align) {
  return OrThrow([&] { return AllocateAlignedOrNull(size, align); });
}
void* operator new[](std::size_t size, std::align_val_t align) {
  return OrThrow([&] { return AllocateAlignedOrNull(size, align); });
}
void* operator new(std::size_t size, std::align_val_t align, const std::nothrow_t&) noexcept {
  return AllocateAlignedOrNull(size, align);
}
void* operator new[](std::size_t size, std::align_val_t align, const std::nothrow_t&) noexcept {
  return AllocateAlignedOrNull(size, align);
}

void operator delete(void* p) noexcept { Free(p); }
void operator delete[](void* p) noexcept { Free(p); }
void operator delete(void* p, std::size_t) noexcept { Free(p); }
void operator delete[](void* p, std::size_t) noexcept { Free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { Free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { Free(p); }
void operator delete(void* p, std::align_val_t) noexcept { Free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { Free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { Free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { Free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { Free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { Free(p); }

#endif  // GLOSSY_HOOK_SANITIZER

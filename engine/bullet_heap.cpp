#include "engine/bullet_heap.hpp"

#include <LinearMath/btAlignedAllocator.h>

#include <array>
#include <cstdlib>
#include <cstring>
#include <mutex>

namespace phui::bullet_heap {

namespace {

// the 16 bytes before every block this heap hands out
struct Header {
  uint32_t size_class;  // index into the free lists, or kLarge
  uint32_t offset;      // bytes from the start of the malloc'd block to the user pointer
  uint64_t magic;       // kMagic; sits right before the user pointer
};
static_assert(sizeof(Header) == 16);

// a non-canonical x86-64 address and an implausible malloc size field: a block from plain
// malloc (its size field) or from Bullet's default aligned allocator (its saved pointer)
// never has it in the 8 bytes before the user pointer
constexpr uint64_t kMagic = 0xB0771E7EA1100C8Dull;
constexpr int kMinShift = 5;   // 32-byte blocks (16 of header, 16 of payload)
constexpr int kMaxShift = 20;  // 1 MiB; larger blocks go to malloc and back each time
constexpr int kClasses = kMaxShift - kMinShift + 1;
constexpr uint32_t kLarge = 0xFFFFFFFFu;

struct FreeBlock {
  FreeBlock* next;
};

struct Heap {
  std::mutex mutex;
  std::array<FreeBlock*, kClasses> free_lists{};  // blocks (their malloc'd start) per class
  std::array<size_t, kClasses> free_count{};      // blocks on each list
  Stats stats;
  bool installed = false;
};

Heap& heap() {
  static Heap* h = new Heap;  // never destroyed: Bullet may free after static destruction
  return *h;
}

int class_of(size_t bytes) {
  // (bytes incl. header) => the smallest class that holds them, or -1 if none does
  int s = kMinShift;
  while (s <= kMaxShift && (size_t{1} << s) < bytes) ++s;
  return s <= kMaxShift ? s - kMinShift : -1;
}

void* allocate(size_t size, size_t alignment) {
  // (size, power-of-two alignment) => zeroed user memory with a Header in front
  if (alignment < alignof(Header)) alignment = alignof(Header);
  const size_t need = size + sizeof(Header) + (alignment - alignof(Header));
  int cls = class_of(need);
  Heap& h = heap();
  char* block = nullptr;
  {
    std::lock_guard<std::mutex> lock(h.mutex);
    ++h.stats.requests;
    // its own class's list, else the next larger class's (a reserved block that no request
    // of its size wanted yet serves a growing array rather than malloc)
    int from = cls;
    if (from >= 0 && !h.free_lists[static_cast<size_t>(from)] && from + 1 < kClasses) ++from;
    if (from >= 0 && h.free_lists[static_cast<size_t>(from)]) {
      FreeBlock* b = h.free_lists[static_cast<size_t>(from)];
      h.free_lists[static_cast<size_t>(from)] = b->next;
      --h.free_count[static_cast<size_t>(from)];
      block = reinterpret_cast<char*>(b);
      cls = from;  // the header names the block's real class: it goes back on that list
      ++h.stats.recycled;
    } else {
      const size_t bytes = cls >= 0 ? size_t{1} << (cls + kMinShift) : need;
      block = static_cast<char*>(std::malloc(bytes));
      if (!block) return nullptr;
      ++h.stats.fresh;
      h.stats.bytes_from_malloc += bytes;
    }
  }
  const uintptr_t first = reinterpret_cast<uintptr_t>(block) + sizeof(Header);
  const uintptr_t user = (first + alignment - 1) & ~(static_cast<uintptr_t>(alignment) - 1);
  Header* hdr = reinterpret_cast<Header*>(user - sizeof(Header));
  hdr->size_class = cls >= 0 ? static_cast<uint32_t>(cls) : kLarge;
  hdr->offset = static_cast<uint32_t>(user - reinterpret_cast<uintptr_t>(block));
  hdr->magic = kMagic;
  std::memset(reinterpret_cast<void*>(user), 0, size);
  return reinterpret_cast<void*>(user);
}

bool ours(const void* p) {
  uint64_t m;
  std::memcpy(&m, static_cast<const char*>(p) - sizeof(uint64_t), sizeof m);
  return m == kMagic;
}

void release(void* p) {
  // (a user pointer of this heap) => its block back on its free list (large: to free())
  Header* hdr = reinterpret_cast<Header*>(static_cast<char*>(p) - sizeof(Header));
  char* block = static_cast<char*>(p) - hdr->offset;
  const uint32_t cls = hdr->size_class;
  hdr->magic = 0;  // a second free of the same pointer is not taken for ours
  Heap& h = heap();
  std::lock_guard<std::mutex> lock(h.mutex);
  ++h.stats.frees;
  if (cls == kLarge) {
    std::free(block);
    return;
  }
  FreeBlock* b = reinterpret_cast<FreeBlock*>(block);
  b->next = h.free_lists[cls];
  h.free_lists[cls] = b;
  ++h.free_count[cls];
}

void* bullet_alloc(size_t size) { return allocate(size, alignof(Header)); }

void bullet_free(void* p) {
  if (!p) return;
  if (ours(p)) {
    release(p);
  } else {
    std::free(p);  // from btAllocDefault (malloc) before install()
  }
}

void* bullet_aligned_alloc(size_t size, int alignment) {
  return allocate(size, alignment > 0 ? static_cast<size_t>(alignment) : alignof(Header));
}

void bullet_aligned_free(void* p) {
  if (!p) return;
  if (ours(p)) {
    release(p);
  } else {
    void* real;  // from btAlignedAllocDefault before install(): it saved malloc's pointer
    std::memcpy(&real, static_cast<char*>(p) - sizeof(void*), sizeof real);
    std::free(real);
  }
}

// the class of a request of `bytes` bytes at the default alignment (as bullet_alloc)
int class_of_request(size_t bytes) { return class_of(bytes + sizeof(Header)); }

}  // namespace

void reserve(size_t bytes, size_t count) {
  const int cls = class_of_request(bytes);
  if (cls < 0) return;
  const auto c = static_cast<size_t>(cls);
  const size_t block_bytes = size_t{1} << (cls + kMinShift);
  Heap& h = heap();
  std::lock_guard<std::mutex> lock(h.mutex);
  while (h.free_count[c] < count) {
    auto* b = static_cast<FreeBlock*>(std::malloc(block_bytes));
    if (!b) return;  // out of memory: the step will ask malloc itself (and fail there)
    b->next = h.free_lists[c];
    h.free_lists[c] = b;
    ++h.free_count[c];
    ++h.stats.reserved;
    h.stats.bytes_from_malloc += block_bytes;
  }
}

size_t free_blocks(size_t bytes) {
  const int cls = class_of_request(bytes);
  if (cls < 0) return 0;
  Heap& h = heap();
  std::lock_guard<std::mutex> lock(h.mutex);
  return h.free_count[static_cast<size_t>(cls)];
}

void install() {
  Heap& h = heap();
  std::lock_guard<std::mutex> lock(h.mutex);
  if (h.installed) return;
  btAlignedAllocSetCustom(bullet_alloc, bullet_free);
  btAlignedAllocSetCustomAligned(bullet_aligned_alloc, bullet_aligned_free);
  h.installed = true;
}

bool installed() {
  Heap& h = heap();
  std::lock_guard<std::mutex> lock(h.mutex);
  return h.installed;
}

Stats stats() {
  Heap& h = heap();
  std::lock_guard<std::mutex> lock(h.mutex);
  return h.stats;
}

}  // namespace phui::bullet_heap

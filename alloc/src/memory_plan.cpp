// SPDX-License-Identifier: MIT
#include "alloc/memory_plan.hpp"

#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iterator>

#include "alloc/allocation_counter.hpp"
#include "alloc/checked_size.hpp"

namespace glossy::alloc {
namespace {

// A line's size for people: its bytes, or "overflows" when they do not fit in 64 bits.
std::string LineSize(std::size_t bytes) {
  return bytes == kSizeOverflow ? std::string("overflows") : FormatBytes(bytes);
}

}  // namespace

MemoryPlan::~MemoryPlan() {
  if (region_ != nullptr) munmap(region_, region_bytes_);
}

Status MemoryPlan::Add(std::string_view name, std::size_t bytes, std::string_view basis) {
  return AddEntry(name, bytes, basis, /*heap=*/false);
}

Status MemoryPlan::AddHeapBound(std::string_view name, std::size_t bytes, std::string_view basis) {
  return AddEntry(name, bytes, basis, /*heap=*/true);
}

void MemoryPlan::RecordHeapUse(std::string_view name, std::size_t bytes) noexcept {
  for (Entry& e : entries_) {
    if (!e.heap || e.name != name) continue;
    e.heap_used = bytes;
    e.heap_high_water = std::max(e.heap_high_water, bytes);
    if (bytes > e.bytes) ++e.heap_over;
    return;
  }
}

Status MemoryPlan::AddEntry(std::string_view name, std::size_t bytes, std::string_view basis,
                            bool heap) {
  if (sealed_ || region_ != nullptr) {
    return Status::Error(ErrorCode::kFailedPrecondition,
                         "memory plan: cannot add '%.*s' after Reserve",
                         static_cast<int>(name.size()), name.data());
  }
  if (name.empty()) {
    return Status::Error(ErrorCode::kInvalidArgument, "memory plan: empty sub-arena name");
  }
  for (const Entry& e : entries_) {
    if (e.name == name) {
      return Status::Error(ErrorCode::kInvalidArgument, "memory plan: '%.*s' planned twice",
                           static_cast<int>(name.size()), name.data());
    }
  }
  // Any size is planned, kSizeOverflow included: Reserve refuses what the budget cannot hold
  // with the plan's true size (or that it overflows) and its largest lines.
  Entry& e = entries_.emplace_back();
  e.name = name;
  e.basis = basis;
  e.bytes = bytes;
  e.heap = heap;
  return Status::Ok();
}

std::size_t MemoryPlan::TotalBytes() const noexcept {
  CheckedSize total;
  for (const Entry& e : entries_) {
    if (!e.heap) total += CheckedSize(e.bytes).RoundUp(kAlignment);
  }
  return total.value();
}

std::size_t MemoryPlan::HeapBoundBytes() const noexcept {
  CheckedSize total;
  for (const Entry& e : entries_) {
    if (e.heap) total += CheckedSize(e.bytes);
  }
  return total.value();
}

std::size_t MemoryPlan::BudgetedBytes() const noexcept {
  return (CheckedSize(TotalBytes()) + CheckedSize(HeapBoundBytes())).value();
}

Status MemoryPlan::Reserve(std::size_t budget_bytes, bool prefault) {
  if (region_ != nullptr) {
    return Status::Error(ErrorCode::kFailedPrecondition, "memory plan: reserved twice");
  }
  const std::size_t total = BudgetedBytes();
  if (total == kSizeOverflow || total > budget_bytes) {
    std::vector<const Entry*> by_size;
    for (const Entry& e : entries_) by_size.push_back(&e);
    std::sort(by_size.begin(), by_size.end(),
              [](const Entry* a, const Entry* b) { return a->bytes > b->bytes; });
    std::string largest;
    for (std::size_t i = 0; i < by_size.size() && i < 3; ++i) {
      if (i > 0) largest += ", ";
      largest += by_size[i]->name;
      largest += ' ';
      largest += LineSize(by_size[i]->bytes);
    }
    if (total == kSizeOverflow) {
      return Status::Error(ErrorCode::kOutOfMemory,
                           "memory plan overflows 64 bits (more than %zu bytes) but "
                           "memory.budget_bytes is %zu; largest: %s",
                           kSizeOverflow, budget_bytes, largest.c_str());
    }
    return Status::Error(ErrorCode::kOutOfMemory,
                         "memory plan needs %zu bytes (%s) but memory.budget_bytes is %zu; "
                         "largest: %s",
                         total, FormatBytes(total).c_str(), budget_bytes, largest.c_str());
  }
  const std::size_t bytes = std::max<std::size_t>(TotalBytes(), kAlignment);
  int flags = MAP_PRIVATE | MAP_ANONYMOUS;
  if (prefault) flags |= MAP_POPULATE;
  void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, flags, -1, 0);
  if (p == MAP_FAILED) {
    return Status::Error(ErrorCode::kOutOfMemory, "memory plan: reserving %zu bytes failed: %s",
                         bytes, std::strerror(errno));
  }
  region_ = static_cast<std::byte*>(p);
  region_bytes_ = bytes;
  std::size_t offset = 0;
  for (Entry& e : entries_) {
    if (e.heap) continue;
    e.arena.Init(std::span<std::byte>(region_ + offset, e.bytes));
    offset += CheckedSize(e.bytes).RoundUp(kAlignment).value();  // the total fits: checked above
  }
  return Status::Ok();
}

Arena* MemoryPlan::Get(std::string_view name) noexcept {
  if (region_ == nullptr) return nullptr;
  for (Entry& e : entries_) {
    if (e.name == name) return e.heap ? nullptr : &e.arena;
  }
  return nullptr;
}

void MemoryPlan::Seal() noexcept {
  sealed_ = true;
  SealHeap();
}

std::vector<MemoryPlanLine> MemoryPlan::Report() const {
  std::vector<MemoryPlanLine> lines;
  lines.reserve(entries_.size());
  for (const Entry& e : entries_) {
    if (e.heap) {
      lines.push_back(
          {e.name, e.basis, e.bytes, e.heap_used, e.heap_high_water, e.heap_over, true});
    } else {
      lines.push_back({e.name, e.basis, e.bytes, e.arena.used(), e.arena.high_water(),
                       e.arena.failures(), false});
    }
  }
  return lines;
}

void MemoryPlan::Line(std::size_t i, std::string_view& name, bool& heap,
                      ResourceStats& stats) const noexcept {
  const Entry& e = entries_[i];
  name = e.name;
  heap = e.heap;
  stats.capacity = e.bytes;
  stats.used = e.heap ? e.heap_used : e.arena.used();
  stats.high_water = e.heap ? e.heap_high_water : e.arena.high_water();
  stats.overflows = e.heap ? e.heap_over : e.arena.failures();
}

std::string MemoryPlan::FormatTable() const {
  std::size_t name_width = 5;
  for (const Entry& e : entries_) name_width = std::max(name_width, e.name.size());
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "%-*s %5s %20s %12s %12s %8s  %s\n",
                static_cast<int>(name_width), "line", "kind", "bytes", "used", "high-water",
                "refused", "sized by");
  out += line;
  std::size_t used = 0;
  for (const MemoryPlanLine& l : Report()) {
    char bytes[24];
    if (l.bytes == kSizeOverflow) {
      std::snprintf(bytes, sizeof bytes, "overflow");
    } else {
      std::snprintf(bytes, sizeof bytes, "%zu", l.bytes);
    }
    std::snprintf(line, sizeof line, "%-*s %5s %20s %12zu %12zu %8llu  %s\n",
                  static_cast<int>(name_width), l.name.c_str(), l.heap ? "heap" : "arena", bytes,
                  l.used, l.high_water, static_cast<unsigned long long>(l.failures),
                  l.basis.c_str());
    out += line;
    used += l.used;
  }
  char total[24];
  if (BudgetedBytes() == kSizeOverflow) {
    std::snprintf(total, sizeof total, "overflow");
  } else {
    std::snprintf(total, sizeof total, "%zu", BudgetedBytes());
  }
  std::snprintf(line, sizeof line,
                "%-*s %5s %20s %12zu  (%s: %s in arenas, %s, + %s heap bounds)\n",
                static_cast<int>(name_width), "total", "", total, used,
                LineSize(BudgetedBytes()).c_str(), LineSize(TotalBytes()).c_str(),
                region_ ? "reserved" : "not reserved", LineSize(HeapBoundBytes()).c_str());
  out += line;
  return out;
}

std::string FormatBytes(std::size_t bytes) {
  char buf[32];
  if (bytes < 1024) {
    std::snprintf(buf, sizeof buf, "%zu B", bytes);
  } else if (bytes < 1024 * 1024) {
    std::snprintf(buf, sizeof buf, "%.1f KiB", static_cast<double>(bytes) / 1024.0);
  } else if (bytes < 1024ull * 1024 * 1024) {
    std::snprintf(buf, sizeof buf, "%.2f MiB", static_cast<double>(bytes) / (1024.0 * 1024.0));
  } else {
    // GiB up to EiB: the plan reports absurd configurations with their true size.
    const char* units[] = {"GiB", "TiB", "PiB", "EiB"};
    double v = static_cast<double>(bytes) / (1024.0 * 1024.0 * 1024.0);
    std::size_t u = 0;
    while (v >= 1024.0 && u + 1 < std::size(units)) {
      v /= 1024.0;
      ++u;
    }
    std::snprintf(buf, sizeof buf, "%.2f %s", v, units[u]);
  }
  return buf;
}

}  // namespace glossy::alloc

// SPDX-License-Identifier: MIT
#include "slam/ordering.hpp"

#include <algorithm>

namespace glossy::slam {
namespace {

constexpr std::uint8_t kVariable = 0;      // not yet eliminated
constexpr std::uint8_t kElement = 1;       // eliminated; its list is the clique it created
constexpr std::uint8_t kAbsorbed = 2;      // an element merged into a newer one
constexpr std::uint32_t kHead = 1u << 31;  // marks a list's first slot while compacting
constexpr std::uint32_t kNotInHeap = UINT32_MAX;

// List space: every edge twice (the quotient graph never needs more), plus room to build new
// elements (at most n variables each) between compactions: n words would do, 2n keep the
// compactions to O(fill / n).
std::size_t ListWords(std::size_t max_variables, std::size_t max_edges) {
  return 2 * max_edges + 2 * max_variables + 1;
}

}  // namespace

std::size_t MinimumDegreeOrdering::RequiredBytes(std::size_t max_variables, std::size_t max_edges) {
  return ListWords(max_variables, max_edges) * sizeof(std::uint32_t) +
         max_variables * (7 * sizeof(std::uint32_t) + 1) + 9 * 64;
}

Status MinimumDegreeOrdering::Init(alloc::Arena& arena, std::size_t max_variables,
                                   std::size_t max_edges) {
  if (max_variables >= kHead) {
    return Status::Error(ErrorCode::kInvalidArgument, "ordering: %zu variables", max_variables);
  }
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(iw_, ListWords(max_variables, max_edges)));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(pe_, max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(len_, max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(elen_, max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(degree_, max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(mark_, max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(heap_, max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(heap_pos_, max_variables));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(status_, max_variables));
  max_n_ = max_variables;
  max_edges_ = max_edges;
  return Status::Ok();
}

std::uint32_t MinimumDegreeOrdering::NextTag(std::size_t n) {
  if (tag_ == UINT32_MAX) {
    std::fill(mark_.begin(), mark_.begin() + static_cast<std::ptrdiff_t>(n), 0u);
    tag_ = 0;
  }
  return ++tag_;
}

bool MinimumDegreeOrdering::HeapLess(std::uint32_t a, std::uint32_t b) const {
  return degree_[a] < degree_[b] || (degree_[a] == degree_[b] && a < b);
}

void MinimumDegreeOrdering::HeapUp(std::size_t at) {
  const std::uint32_t v = heap_[at];
  while (at > 0) {
    const std::size_t up = (at - 1) / 2;
    if (!HeapLess(v, heap_[up])) break;
    heap_[at] = heap_[up];
    heap_pos_[heap_[at]] = static_cast<std::uint32_t>(at);
    at = up;
  }
  heap_[at] = v;
  heap_pos_[v] = static_cast<std::uint32_t>(at);
}

void MinimumDegreeOrdering::HeapDown(std::size_t at) {
  const std::uint32_t v = heap_[at];
  for (;;) {
    std::size_t child = 2 * at + 1;
    if (child >= heap_size_) break;
    if (child + 1 < heap_size_ && HeapLess(heap_[child + 1], heap_[child])) ++child;
    if (!HeapLess(heap_[child], v)) break;
    heap_[at] = heap_[child];
    heap_pos_[heap_[at]] = static_cast<std::uint32_t>(at);
    at = child;
  }
  heap_[at] = v;
  heap_pos_[v] = static_cast<std::uint32_t>(at);
}

std::size_t MinimumDegreeOrdering::Compact(std::size_t n, std::size_t end) {
  // Each live list's first slot is replaced by its owner (flagged) and the displaced word
  // parked in pe_; one sweep in storage order then slides the lists down.
  for (std::size_t j = 0; j < n; ++j) {
    if (status_[j] == kAbsorbed || len_[j] == 0) continue;
    const std::uint32_t head = iw_[pe_[j]];
    iw_[pe_[j]] = kHead | static_cast<std::uint32_t>(j);
    pe_[j] = head;
  }
  std::size_t dst = 0;
  for (std::size_t src = 0; src < end; ++src) {
    if ((iw_[src] & kHead) == 0) continue;  // a dead word
    const std::uint32_t j = iw_[src] & ~kHead;
    const std::uint32_t length = len_[j];
    iw_[dst] = pe_[j];
    pe_[j] = static_cast<std::uint32_t>(dst);
    for (std::uint32_t k = 1; k < length; ++k) iw_[dst + k] = iw_[src + k];
    dst += length;
    src += length - 1;
  }
  return dst;
}

Status MinimumDegreeOrdering::Compute(
    std::size_t n, std::span<const std::pair<std::uint32_t, std::uint32_t>> edges,
    std::span<const std::uint8_t> constrained, std::span<std::uint32_t> order) {
  if (n > max_n_ || edges.size() > max_edges_) {
    return Status::Error(ErrorCode::kCapacityExceeded,
                         "ordering: %zu variables and %zu pairs, capacity %zu/%zu", n, edges.size(),
                         max_n_, max_edges_);
  }
  GLOSSY_ASSERT(order.size() >= n, "order has %zu slots for %zu variables", order.size(), n);
  GLOSSY_ASSERT(constrained.empty() || constrained.size() >= n, "%zu constraint flags for %zu",
                constrained.size(), n);
  const auto un = static_cast<std::uint32_t>(n);
  // Adjacency lists (CSR in iw_), then duplicates removed in place.
  std::fill(len_.begin(), len_.begin() + static_cast<std::ptrdiff_t>(n), 0u);
  for (const auto& [u, v] : edges) {
    GLOSSY_ASSERT(u < n && v < n, "edge (%u, %u) of %zu", u, v, n);
    if (u == v) continue;
    ++len_[u];
    ++len_[v];
  }
  std::size_t end = 0;
  for (std::size_t v = 0; v < n; ++v) {
    pe_[v] = static_cast<std::uint32_t>(end);
    end += len_[v];
    len_[v] = 0;
  }
  for (const auto& [u, v] : edges) {
    if (u == v) continue;
    iw_[pe_[u] + len_[u]++] = v;
    iw_[pe_[v] + len_[v]++] = u;
  }
  std::fill(mark_.begin(), mark_.begin() + static_cast<std::ptrdiff_t>(n), 0u);
  tag_ = 0;
  heap_size_ = 0;
  for (std::uint32_t v = 0; v < un; ++v) {
    const std::uint32_t tag = NextTag(n);
    mark_[v] = tag;
    std::uint32_t kept = 0;
    for (std::uint32_t k = 0; k < len_[v]; ++k) {
      const std::uint32_t u = iw_[pe_[v] + k];
      if (mark_[u] == tag) continue;
      mark_[u] = tag;
      iw_[pe_[v] + kept++] = u;
    }
    len_[v] = kept;
    elen_[v] = 0;
    degree_[v] = kept;
    status_[v] = kVariable;
    heap_pos_[v] = kNotInHeap;
    if (constrained.empty() || !constrained[v]) {
      heap_[heap_size_] = v;
      heap_pos_[v] = static_cast<std::uint32_t>(heap_size_++);
    }
  }
  for (std::size_t i = heap_size_ / 2; i-- > 0;) HeapDown(i);

  std::size_t alive = n;
  std::uint32_t next_constrained = 0;
  for (std::size_t step = 0; step < n; ++step) {
    std::uint32_t p;
    if (heap_size_ > 0) {
      p = heap_[0];
      heap_pos_[p] = kNotInHeap;
      if (--heap_size_ > 0) {
        heap_[0] = heap_[heap_size_];
        HeapDown(0);
      }
    } else {  // only constrained variables remain: take them in index order
      while (status_[next_constrained] != kVariable) ++next_constrained;
      p = next_constrained;
    }
    order[step] = p;
    --alive;
    // The new element L_p: p's variables and the variables of p's elements, which it absorbs.
    if (end + alive > iw_.size()) end = Compact(n, end);
    GLOSSY_ASSERT(end + alive <= iw_.size(), "ordering: %zu + %zu words of %zu", end, alive,
                  iw_.size());
    const std::uint32_t in_lp = NextTag(n);
    mark_[p] = in_lp;
    const std::size_t lp_start = end;
    const std::uint32_t p_begin = pe_[p], p_len = len_[p], p_elen = elen_[p];
    auto take = [&](std::uint32_t v) {
      if (status_[v] != kVariable || mark_[v] == in_lp) return;
      mark_[v] = in_lp;
      iw_[end++] = v;
    };
    for (std::uint32_t k = 0; k < p_elen; ++k) {
      const std::uint32_t e = iw_[p_begin + k];
      for (std::uint32_t q = 0; q < len_[e]; ++q) take(iw_[pe_[e] + q]);
      status_[e] = kAbsorbed;
      len_[e] = 0;
    }
    for (std::uint32_t k = p_elen; k < p_len; ++k) take(iw_[p_begin + k]);
    status_[p] = kElement;
    pe_[p] = static_cast<std::uint32_t>(lp_start);
    len_[p] = static_cast<std::uint32_t>(end - lp_start);
    elen_[p] = 0;
    // Each variable of L_p: drop absorbed elements and variables now reached through p, and
    // add p (there is room: p or one of p's elements was in its list).
    for (std::size_t k = lp_start; k < end; ++k) {
      const std::uint32_t i = iw_[k];
      const std::uint32_t begin = pe_[i];
      std::uint32_t elements = 0;
      for (std::uint32_t q = 0; q < elen_[i]; ++q) {
        const std::uint32_t e = iw_[begin + q];
        if (status_[e] == kElement) iw_[begin + elements++] = e;
      }
      std::uint32_t kept = elements;
      for (std::uint32_t q = elen_[i]; q < len_[i]; ++q) {
        const std::uint32_t v = iw_[begin + q];
        if (status_[v] == kVariable && mark_[v] != in_lp) iw_[begin + kept++] = v;
      }
      GLOSSY_ASSERT(kept < len_[i], "variable %u of element %u has no slot", i, p);
      iw_[begin + kept] = iw_[begin + elements];  // first variable to the end, p in its place
      iw_[begin + elements] = p;
      elen_[i] = elements + 1;
      len_[i] = kept + 1;
    }
    // Exact external degrees of L_p's variables: |⋃ L_e ∪ A_i| without i.
    for (std::size_t k = lp_start; k < end; ++k) {
      const std::uint32_t i = iw_[k];
      if (heap_pos_[i] == kNotInHeap) continue;  // constrained: its degree is never used
      const std::uint32_t tag = NextTag(n);
      mark_[i] = tag;
      std::uint32_t d = 0;
      const std::uint32_t begin = pe_[i];
      for (std::uint32_t q = 0; q < len_[i]; ++q) {
        const std::uint32_t x = iw_[begin + q];
        if (q < elen_[i]) {
          for (std::uint32_t r = 0; r < len_[x]; ++r) {
            const std::uint32_t v = iw_[pe_[x] + r];
            if (mark_[v] != tag) {
              mark_[v] = tag;
              ++d;
            }
          }
        } else if (mark_[x] != tag) {
          mark_[x] = tag;
          ++d;
        }
      }
      const std::uint32_t old = degree_[i];
      degree_[i] = d;
      if (d < old) {
        HeapUp(heap_pos_[i]);
      } else if (d > old) {
        HeapDown(heap_pos_[i]);
      }
    }
  }
  return Status::Ok();
}

}  // namespace glossy::slam

// SPDX-License-Identifier: MIT
#include "alloc/arena.hpp"

#include <bit>

namespace glossy::alloc {

void Arena::Init(std::span<std::byte> region) noexcept {
  region_ = region;
  used_ = 0;
  high_water_ = 0;
  failures_ = 0;
}

Status Arena::Refuse(std::size_t bytes, std::size_t align) noexcept {
  ++failures_;
  if (align == 0 || !std::has_single_bit(align)) {
    return Status::Error(ErrorCode::kInvalidArgument, "arena: alignment %zu is not a power of two",
                         align);
  }
  return Status::Error(ErrorCode::kOutOfMemory,
                       "arena exhausted: %zu bytes (align %zu) requested, %zu of %zu free", bytes,
                       align, region_.size() - used_, region_.size());
}

Status Arena::Rewind(Mark mark) noexcept {
  if (mark.offset > used_) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "arena: rewind to offset %zu beyond the current position %zu", mark.offset,
                         used_);
  }
  used_ = mark.offset;
  return Status::Ok();
}

bool Arena::Owns(const void* p) const noexcept {
  const auto base = reinterpret_cast<std::uintptr_t>(region_.data());
  const auto q = reinterpret_cast<std::uintptr_t>(p);
  return q >= base && q < base + region_.size();
}

}  // namespace glossy::alloc

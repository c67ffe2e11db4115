// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>

#include "alloc/arena.hpp"
#include "alloc/status.hpp"
#include "geometry/se3.hpp"

namespace glossy::slam {

using geometry::Mat6;
using geometry::Vec6;

/// Sparse Cholesky H = L Lᵀ of a symmetric positive-definite matrix made of 6 × 6 blocks, in
/// fixed-capacity storage from an arena. Columns are in elimination order (the caller permutes).
/// Analyze computes the elimination tree and the block pattern of L from the pattern of H;
/// Factorize is left-looking and can recompute only the columns whose inputs changed (a set
/// closed under elimination-tree ancestors), which is what incremental updates use.
class BlockCholesky {
 public:
  BlockCholesky() = default;
  BlockCholesky(const BlockCholesky&) = delete;
  BlockCholesky& operator=(const BlockCholesky&) = delete;

  /// Arena bytes for `max_columns` block columns, `max_blocks` off-diagonal blocks of L and
  /// `max_entries` off-diagonal entries in the pattern of H given to Analyze. With
  /// `keep_values` L and H are double-buffered (2 × 288 bytes more per block) so that Analyze
  /// can carry values over; without it Analyze(…, keep = true) is refused.
  static std::size_t RequiredBytes(std::size_t max_columns, std::size_t max_blocks,
                                   std::size_t max_entries, bool keep_values = true);

  [[nodiscard]] Status Init(alloc::Arena& arena, std::size_t max_columns, std::size_t max_blocks,
                            std::size_t max_entries, bool keep_values = true);

  /// Off-diagonal blocks of L for an n-column pattern (as given to Analyze), without storage
  /// from an arena: a sizing helper for tools, which allocates O(n + entries) on the heap.
  [[nodiscard]] static std::size_t CountBlocks(
      std::size_t n, std::span<const std::pair<std::uint32_t, std::uint32_t>> entries);

  /// Symbolic analysis of an n-column matrix whose strictly lower off-diagonal blocks are
  /// `entries` (row > column; duplicates allowed). Fails when L would exceed the block
  /// capacity. Without `keep`, H is zeroed. With `keep` (the first columns and their order are
  /// those of the previous analysis, new columns come last), H's values carry over block by
  /// block, and L's for every column whose pattern did not change; the next partial
  /// Factorize recomputes the others.
  [[nodiscard]] Status Analyze(std::size_t n,
                               std::span<const std::pair<std::uint32_t, std::uint32_t>> entries,
                               bool keep = false);

  /// Index of the off-diagonal block (row, col), row > col, in the pattern of L; -1 if absent.
  [[nodiscard]] std::int64_t Find(std::uint32_t row, std::uint32_t col) const;

  /// H's diagonal block of column j, and its off-diagonal block at a slot from Find.
  Mat6& HDiag(std::size_t j) { return h_diag_[j]; }
  Mat6& HOff(std::size_t slot) { return h_off_[slot]; }

  /// Factorizes H + λ·diag(H). `dirty` (size n, may be empty for all columns) marks columns
  /// whose H changed; they and their ancestors are recomputed, the rest kept. Returns the
  /// number of columns recomputed, or an error naming the column that was not positive
  /// definite (also kept in failed_column()).
  [[nodiscard]] Result<std::size_t> Factorize(double lambda, std::span<std::uint8_t> dirty);

  /// Solves L Lᵀ x = r in place (r has n blocks).
  void Solve(std::span<Vec6> r) const;
  /// Solves L Lᵀ X = R in place for 6 right-hand sides per block; blocks before `first_nonzero`
  /// must be zero (they are skipped in the forward pass).
  void Solve(std::span<Mat6> R, std::size_t first_nonzero) const;

  /// L's diagonal block of column j.
  [[nodiscard]] const Mat6& LDiag(std::size_t j) const { return l_diag_[j]; }
  /// Number of columns analysed.
  [[nodiscard]] std::size_t size() const { return n_; }
  /// Off-diagonal blocks of L (the fill, including H's own pattern).
  [[nodiscard]] std::size_t num_blocks() const { return n_ == 0 ? 0 : col_ptr_[n_]; }
  /// Elimination-tree parent of column j (-1 for a root).
  [[nodiscard]] std::int32_t parent(std::size_t j) const { return parent_[j]; }
  /// The column the last failed Factorize stopped at (-1 after a success).
  [[nodiscard]] std::int64_t failed_column() const { return failed_column_; }

 private:
  std::size_t n_ = 0;
  std::int64_t failed_column_ = -1;
  std::span<std::int32_t> parent_, ancestor_, mark_, map_;
  std::span<std::uint32_t> col_ptr_, row_idx_;             // column structure of L (rows ascending)
  std::span<std::uint32_t> row_ptr_, row_slot_, row_col_;  // row j: slots and columns of L_jk
  std::span<std::uint32_t> hrow_ptr_, hrow_col_, fill_;
  std::span<Mat6> l_diag_, l_off_, h_diag_, h_off_;
  // The previous analysis, kept while the next one carries values over.
  std::span<std::uint32_t> old_col_ptr_, old_row_idx_;
  std::span<Mat6> old_l_off_, old_h_off_;
  std::span<std::uint8_t> changed_;  // columns whose L must be recomputed by the next Factorize
  bool keep_values_ = true;
};

}  // namespace glossy::slam

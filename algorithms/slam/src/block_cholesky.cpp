// SPDX-License-Identifier: MIT
#include "slam/block_cholesky.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <vector>

namespace glossy::slam {

std::size_t BlockCholesky::RequiredBytes(std::size_t max_columns, std::size_t max_blocks,
                                         std::size_t max_entries, bool keep_values) {
  const std::size_t n = max_columns;
  const std::size_t buffers = keep_values ? 2 : 1;
  return 4 * n * sizeof(std::int32_t) + (2 * (n + 1) + 3 * max_blocks) * sizeof(std::uint32_t) +
         ((n + 1) + max_entries + n) * sizeof(std::uint32_t) +
         (2 * n + 2 * buffers * max_blocks) * sizeof(Mat6) +
         (buffers - 1) * ((n + 1) + max_blocks) * sizeof(std::uint32_t) + n + 24 * 64;
}

std::size_t BlockCholesky::CountBlocks(
    std::size_t n, std::span<const std::pair<std::uint32_t, std::uint32_t>> entries) {
  // Rows of the strictly lower pattern, the elimination tree, then |row subtree| per row
  // (the same walk as Analyze).
  std::vector<std::uint32_t> row_ptr(n + 1, 0), cols(entries.size());
  for (const auto& [row, col] : entries) {
    GLOSSY_ASSERT(row > col && row < n, "pattern entry (%u, %u) of %zu", row, col, n);
    ++row_ptr[row + 1];
  }
  for (std::size_t i = 0; i < n; ++i) row_ptr[i + 1] += row_ptr[i];
  std::vector<std::uint32_t> cursor(row_ptr.begin(), row_ptr.end() - 1);
  for (const auto& [row, col] : entries) cols[cursor[row]++] = col;
  std::vector<std::int32_t> parent(n, -1), ancestor(n, -1), mark(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::uint32_t p = row_ptr[i]; p < row_ptr[i + 1]; ++p) {
      std::int32_t k = static_cast<std::int32_t>(cols[p]);
      while (k != -1 && k < static_cast<std::int32_t>(i)) {
        const std::int32_t next = ancestor[static_cast<std::size_t>(k)];
        ancestor[static_cast<std::size_t>(k)] = static_cast<std::int32_t>(i);
        if (next == -1) parent[static_cast<std::size_t>(k)] = static_cast<std::int32_t>(i);
        k = next;
      }
    }
  }
  std::size_t total = 0;
  for (std::size_t i = 0; i < n; ++i) {
    mark[i] = static_cast<std::int32_t>(i);
    for (std::uint32_t p = row_ptr[i]; p < row_ptr[i + 1]; ++p) {
      for (std::int32_t k = static_cast<std::int32_t>(cols[p]);
           mark[static_cast<std::size_t>(k)] != static_cast<std::int32_t>(i);
           k = parent[static_cast<std::size_t>(k)]) {
        mark[static_cast<std::size_t>(k)] = static_cast<std::int32_t>(i);
        ++total;
      }
    }
  }
  return total;
}

Status BlockCholesky::Init(alloc::Arena& arena, std::size_t max_columns, std::size_t max_blocks,
                           std::size_t max_entries, bool keep_values) {
  if (!l_diag_.empty()) {
    return Status::Error(ErrorCode::kFailedPrecondition, "cholesky: Init twice");
  }
  const std::size_t n = max_columns;
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(parent_, n));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(ancestor_, n));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(mark_, n));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(map_, n));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(col_ptr_, n + 1));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(row_idx_, max_blocks));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(row_ptr_, n + 1));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(row_slot_, max_blocks));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(row_col_, max_blocks));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(hrow_ptr_, n + 1));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(hrow_col_, max_entries));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(fill_, n));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(l_diag_, n));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(h_diag_, n));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(l_off_, max_blocks));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(h_off_, max_blocks));
  if (keep_values) {
    GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(old_col_ptr_, n + 1));
    GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(old_row_idx_, max_blocks));
    GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(old_l_off_, max_blocks));
    GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(old_h_off_, max_blocks));
  }
  keep_values_ = keep_values;
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(changed_, n));
  return Status::Ok();
}

Status BlockCholesky::Analyze(std::size_t n,
                              std::span<const std::pair<std::uint32_t, std::uint32_t>> entries,
                              bool keep) {
  if (n > l_diag_.size()) {
    return Status::Error(ErrorCode::kCapacityExceeded, "cholesky: %zu columns, capacity %zu", n,
                         l_diag_.size());
  }
  if (entries.size() > hrow_col_.size()) {
    return Status::Error(ErrorCode::kCapacityExceeded,
                         "cholesky: %zu pattern entries, capacity %zu", entries.size(),
                         hrow_col_.size());
  }
  if (keep && !keep_values_) {
    return Status::Error(ErrorCode::kFailedPrecondition,
                         "cholesky: initialised without the buffers to keep values");
  }
  const std::size_t old_n = keep ? n_ : 0;
  if (keep) {
    GLOSSY_ASSERT(n >= old_n, "a kept analysis cannot drop columns (%zu < %zu)", n, old_n);
    std::swap(col_ptr_, old_col_ptr_);
    std::swap(row_idx_, old_row_idx_);
    std::swap(l_off_, old_l_off_);
    std::swap(h_off_, old_h_off_);
  }
  n_ = 0;  // invalid until the analysis succeeds
  // Rows of H's strictly lower pattern (CSR), duplicates kept (harmless below).
  std::fill(hrow_ptr_.begin(), hrow_ptr_.begin() + static_cast<std::ptrdiff_t>(n + 1), 0u);
  for (const auto& [row, col] : entries) {
    GLOSSY_ASSERT(row > col && row < n, "pattern entry (%u, %u) of %zu", row, col, n);
    ++hrow_ptr_[row + 1];
  }
  for (std::size_t i = 0; i < n; ++i) hrow_ptr_[i + 1] += hrow_ptr_[i];
  for (std::size_t i = 0; i < n; ++i) fill_[i] = hrow_ptr_[i];
  for (const auto& [row, col] : entries) hrow_col_[fill_[row]++] = col;

  // Elimination tree (Liu's algorithm with path compression).
  for (std::size_t i = 0; i < n; ++i) {
    parent_[i] = -1;
    ancestor_[i] = -1;
    for (std::uint32_t p = hrow_ptr_[i]; p < hrow_ptr_[i + 1]; ++p) {
      std::int32_t k = static_cast<std::int32_t>(hrow_col_[p]);
      while (k != -1 && k < static_cast<std::int32_t>(i)) {
        const std::int32_t next = ancestor_[k];
        ancestor_[k] = static_cast<std::int32_t>(i);
        if (next == -1) parent_[k] = static_cast<std::int32_t>(i);
        k = next;
      }
    }
  }

  // Row structure of L by row subtrees: counts first, then the structures.
  auto for_each_in_row = [&](std::size_t i, auto&& visit) {
    mark_[i] = static_cast<std::int32_t>(i);
    for (std::uint32_t p = hrow_ptr_[i]; p < hrow_ptr_[i + 1]; ++p) {
      for (std::int32_t k = static_cast<std::int32_t>(hrow_col_[p]);
           mark_[k] != static_cast<std::int32_t>(i); k = parent_[k]) {
        mark_[k] = static_cast<std::int32_t>(i);
        visit(static_cast<std::uint32_t>(k));
      }
    }
  };
  for (std::size_t i = 0; i < n; ++i) mark_[i] = -1;
  std::fill(fill_.begin(), fill_.begin() + static_cast<std::ptrdiff_t>(n), 0u);
  std::size_t total = 0;
  row_ptr_[0] = 0;
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t in_row = 0;
    for_each_in_row(i, [&](std::uint32_t k) {
      ++fill_[k];
      ++in_row;
    });
    total += in_row;
    row_ptr_[i + 1] = static_cast<std::uint32_t>(std::min<std::size_t>(total, UINT32_MAX));
  }
  if (total > l_off_.size()) {
    return Status::Error(ErrorCode::kCapacityExceeded,
                         "cholesky: the factor needs %zu blocks, capacity %zu", total,
                         l_off_.size());
  }
  col_ptr_[0] = 0;
  for (std::size_t j = 0; j < n; ++j) col_ptr_[j + 1] = col_ptr_[j] + fill_[j];
  for (std::size_t j = 0; j < n; ++j) fill_[j] = col_ptr_[j];
  for (std::size_t i = 0; i < n; ++i) mark_[i] = -1;
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t r = row_ptr_[i];
    for_each_in_row(i, [&](std::uint32_t k) {
      const std::uint32_t slot = fill_[k]++;
      row_idx_[slot] = static_cast<std::uint32_t>(i);  // rows arrive in ascending order
      row_col_[r] = k;
      row_slot_[r++] = slot;
    });
  }
  n_ = n;
  // Old columns keep their flag (one that a failed factorisation left invalid stays so);
  // new columns must be computed.
  for (std::size_t j = keep ? old_n : 0; j < n; ++j) changed_[j] = 1;
  if (!keep) {
    for (std::size_t s = 0; s < total; ++s) h_off_[s].setZero();
    for (std::size_t j = 0; j < n; ++j) h_diag_[j].setZero();
    return Status::Ok();
  }
  for (std::size_t s = col_ptr_[old_n]; s < total; ++s) h_off_[s].setZero();  // new columns
  // Carry values over column by column: H wherever the block existed, L where the column's
  // pattern is unchanged (merge of two ascending row lists).
  for (std::size_t j = old_n; j < n; ++j) h_diag_[j].setZero();
  for (std::size_t j = 0; j < old_n; ++j) {
    std::uint32_t o = old_col_ptr_[j];
    const std::uint32_t o_end = old_col_ptr_[j + 1];
    bool same = (o_end - o) == (col_ptr_[j + 1] - col_ptr_[j]);
    for (std::uint32_t s = col_ptr_[j]; s < col_ptr_[j + 1]; ++s) {
      while (o < o_end && old_row_idx_[o] < row_idx_[s]) {
        ++o;
        same = false;
      }
      if (o < o_end && old_row_idx_[o] == row_idx_[s]) {
        h_off_[s] = old_h_off_[o];
        l_off_[s] = old_l_off_[o];
        ++o;
      } else {
        h_off_[s].setZero();  // fill that H does not have
        same = false;
      }
    }
    changed_[j] = (same && !changed_[j]) ? 0 : 1;
  }
  return Status::Ok();
}

std::int64_t BlockCholesky::Find(std::uint32_t row, std::uint32_t col) const {
  const auto first = row_idx_.begin() + col_ptr_[col];
  const auto last = row_idx_.begin() + col_ptr_[col + 1];
  const auto it = std::lower_bound(first, last, row);
  if (it == last || *it != row) return -1;
  return it - row_idx_.begin();
}

Result<std::size_t> BlockCholesky::Factorize(double lambda, std::span<std::uint8_t> dirty) {
  const bool partial = !dirty.empty() && lambda == 0;
  if (partial) {
    GLOSSY_ASSERT(dirty.size() >= n_, "dirty flags %zu < %zu", dirty.size(), n_);
    for (std::size_t j = 0; j < n_; ++j) {
      if (changed_[j]) dirty[j] = 1;
      if (dirty[j] && parent_[j] >= 0) dirty[static_cast<std::size_t>(parent_[j])] = 1;
    }
  }
  std::size_t recomputed = 0;
  failed_column_ = -1;
  for (std::size_t j = 0; j < n_; ++j) {
    if (partial && !dirty[j]) continue;
    ++recomputed;
    Mat6 D = h_diag_[j];
    if (lambda > 0) D.diagonal() += lambda * h_diag_[j].diagonal();
    const std::uint32_t begin = col_ptr_[j], end = col_ptr_[j + 1];
    for (std::uint32_t s = begin; s < end; ++s) {
      l_off_[s] = h_off_[s];
      map_[row_idx_[s]] = static_cast<std::int32_t>(s);
    }
    // Left-looking: subtract the contributions of every column k with L_jk ≠ 0.
    for (std::uint32_t r = row_ptr_[j]; r < row_ptr_[j + 1]; ++r) {
      const std::uint32_t slot_jk = row_slot_[r];
      const Mat6& L_jk = l_off_[slot_jk];
      D.noalias() -= L_jk * L_jk.transpose();
      // Column k's rows after j are all in column j's pattern.
      const std::uint32_t col_end = col_ptr_[row_col_[r] + 1];
      for (std::uint32_t s2 = slot_jk + 1; s2 < col_end; ++s2) {
        l_off_[static_cast<std::size_t>(map_[row_idx_[s2]])].noalias() -=
            l_off_[s2] * L_jk.transpose();
      }
    }
    if (!D.allFinite()) {
      for (std::size_t k = j; k < n_; ++k) changed_[k] = 1;
      failed_column_ = static_cast<std::int64_t>(j);
      return Status::Error(ErrorCode::kOutOfRange, "cholesky: column %zu is not finite", j);
    }
    Eigen::LLT<Mat6> llt(D);
    if (llt.info() != Eigen::Success) {
      for (std::size_t k = j; k < n_; ++k) changed_[k] = 1;  // no valid factor from here on
      failed_column_ = static_cast<std::int64_t>(j);
      return Status::Error(ErrorCode::kFailedPrecondition,
                           "cholesky: column %zu is not positive definite", j);
    }
    changed_[j] = 0;
    l_diag_[j] = llt.matrixL();
    // L_ij = T_ij L_jj⁻ᵀ: one 6 × 6 product per block with the inverse computed once.
    Mat6 inv_t = Mat6::Identity();
    l_diag_[j].triangularView<Eigen::Lower>().solveInPlace(inv_t);
    inv_t.transposeInPlace();
    for (std::uint32_t s = begin; s < end; ++s) {
      const Mat6 T = l_off_[s];
      l_off_[s].noalias() = T * inv_t;
    }
  }
  if (lambda > 0) {
    // A damped factor is not the factor of H: the next partial factorisation starts afresh.
    for (std::size_t j = 0; j < n_; ++j) changed_[j] = 1;
  }
  return recomputed;
}

namespace {

template <class Block>
void SolveImpl(std::span<Block> r, std::size_t first, std::size_t n,
               std::span<const std::uint32_t> col_ptr, std::span<const std::uint32_t> row_idx,
               std::span<const Mat6> l_diag, std::span<const Mat6> l_off) {
  for (std::size_t j = first; j < n; ++j) {
    l_diag[j].triangularView<Eigen::Lower>().solveInPlace(r[j]);
    for (std::uint32_t s = col_ptr[j]; s < col_ptr[j + 1]; ++s) {
      r[row_idx[s]].noalias() -= l_off[s] * r[j];
    }
  }
  for (std::size_t j = n; j-- > 0;) {
    for (std::uint32_t s = col_ptr[j]; s < col_ptr[j + 1]; ++s) {
      r[j].noalias() -= l_off[s].transpose() * r[row_idx[s]];
    }
    l_diag[j].transpose().triangularView<Eigen::Upper>().solveInPlace(r[j]);
  }
}

}  // namespace

void BlockCholesky::Solve(std::span<Vec6> r) const {
  SolveImpl<Vec6>(r, 0, n_, col_ptr_, row_idx_, l_diag_, l_off_);
}

void BlockCholesky::Solve(std::span<Mat6> R, std::size_t first_nonzero) const {
  SolveImpl<Mat6>(R, first_nonzero, n_, col_ptr_, row_idx_, l_diag_, l_off_);
}

}  // namespace glossy::slam

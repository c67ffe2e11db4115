// SPDX-License-Identifier: MIT
// glossyd's read-only status server on Civetweb (ARCHITECTURE.md §4.10, docs/status-api.md):
// GET /api/status, /api/history, /api/map, /api/schema, /metrics and the operator page (/,
// /app.js, /style.css, /chart.js, all embedded in the binary: no file-system access). GET and
// HEAD only (405 otherwise), 404 for anything else, 413 for a request with a body or larger than
// web.max_request_bytes, security headers on every answer. A fixed number of worker threads
// each copy the published values into their own buffers (from the memory plan) and render
// there, so the mission never waits for a reader and a slow client only holds its own worker.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "alloc/memory_plan.hpp"
#include "alloc/status.hpp"
#include "config/config.hpp"
#include "status/history.hpp"
#include "status/publisher.hpp"
#include "status/snapshot.hpp"
#include "web/render.hpp"

struct mg_context;
struct mg_connection;

namespace glossy::web {

/// How the server listens and what it accepts.
struct ServerOptions {
  std::string bind_address = "127.0.0.1";  ///< An IP literal.
  std::uint16_t port = 8080;               ///< 0: a free port the system picks (see Port()).
  std::uint32_t threads = 2;               ///< Worker threads (requests served at once).
  std::size_t max_request_bytes = 8192;    ///< Request line and headers.
  std::uint32_t request_timeout_ms = 2000;
};

/// web.* of the configuration.
[[nodiscard]] ServerOptions ServerOptionsFromConfig(const config::Config& c);

/// What the server shows: values the mission publishes (each must outlive the server).
struct Sources {
  const status::Publisher<status::Snapshot>* snapshot = nullptr;
  const status::Publisher<status::History>* history = nullptr;
  const status::Publisher<status::TopView>* top_view = nullptr;
};

class StatusServer {
 public:
  /// The plan's line for the workers' buffers (a copy of each published value and the largest
  /// response, per worker).
  static constexpr const char* kBufferLine = "web.buffers";
  /// The heap bound for Civetweb's own allocations (its context, per-worker connection
  /// buffers of max_request_bytes, and the listening sockets).
  static constexpr const char* kHeapLine = "web.civetweb";

  StatusServer() = default;
  StatusServer(const StatusServer&) = delete;
  StatusServer& operator=(const StatusServer&) = delete;
  ~StatusServer();

  [[nodiscard]] static std::size_t RequiredBytes(const ServerOptions& o) noexcept;
  [[nodiscard]] static std::size_t HeapBoundBytes(const ServerOptions& o) noexcept;
  /// Declares kBufferLine and kHeapLine.
  [[nodiscard]] static Status AddToPlan(const ServerOptions& o, alloc::MemoryPlan& plan);

  /// Takes the buffers from the plan (reserved, not sealed) and starts listening. Fails, naming
  /// the address, when the port cannot be bound. Once per server (its buffers are taken once).
  [[nodiscard]] Status Start(const ServerOptions& o, alloc::MemoryPlan& plan,
                             const Sources& sources);
  /// Stops the workers (waits for requests in progress, bounded by the request timeout).
  void Stop() noexcept;
  [[nodiscard]] bool running() const noexcept { return context_ != nullptr; }
  /// The port it listens on (the system's pick when the options said 0).
  [[nodiscard]] std::uint16_t Port() const noexcept { return port_; }
  [[nodiscard]] ServerCounters Counters() const noexcept;
  /// True when a server thread could not lower its priority (it then runs at the mission's).
  [[nodiscard]] bool LowPriorityFailed() const noexcept {
    return low_priority_failed_.load(std::memory_order_relaxed);
  }
  /// Called from Civetweb's log callback.
  void CountLogMessage() noexcept { log_messages_.fetch_add(1, std::memory_order_relaxed); }
  /// Called from Civetweb's thread-start callback.
  void MarkLowPriorityFailed() noexcept {
    low_priority_failed_.store(true, std::memory_order_relaxed);
  }

  /// Serves one request on `conn` (Civetweb's begin_request callback). Public for the callback.
  int Handle(mg_connection* conn) noexcept;
  /// Writes a whole answer with the security headers (Civetweb's own refusals too).
  int Answer(mg_connection* conn, int code, std::string_view type, std::string_view body, bool head,
             bool no_store, std::string_view extra_header = "") noexcept;

 private:
  struct Worker;
  Worker* TakeWorker() noexcept;
  int Serve(mg_connection* conn) noexcept;
  void Count(int code) noexcept;

  ServerOptions options_;
  Sources sources_;
  mg_context* context_ = nullptr;
  std::span<Worker> workers_;
  std::atomic<std::uint32_t> workers_taken_{0};
  std::uint16_t port_ = 0;
  std::atomic<std::uint64_t> requests_{0}, errors_{0}, not_ready_{0}, too_large_{0},
      log_messages_{0};
  std::atomic<bool> low_priority_failed_{false};
};

}  // namespace glossy::web

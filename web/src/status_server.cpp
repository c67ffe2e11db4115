// SPDX-License-Identifier: MIT
#include "web/status_server.hpp"

#include <civetweb.h>
#include <strings.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <new>
#include <string_view>

#include "alloc/allocation_counter.hpp"
#include "alloc/checked_size.hpp"

extern "C" {
extern const unsigned char glossy_web_index_html[];
extern const unsigned long glossy_web_index_html_size;
extern const unsigned char glossy_web_app_js[];
extern const unsigned long glossy_web_app_js_size;
extern const unsigned char glossy_web_style_css[];
extern const unsigned long glossy_web_style_css_size;
extern const unsigned char glossy_web_chart_js[];
extern const unsigned long glossy_web_chart_js_size;
extern const unsigned char glossy_web_favicon_svg[];
extern const unsigned long glossy_web_favicon_svg_size;
extern const unsigned char glossy_web_schema_json[];
extern const unsigned long glossy_web_schema_json_size;
}

namespace glossy::web {

namespace {

constexpr std::string_view kSecurityHeaders =
    "Content-Security-Policy: default-src 'none'; script-src 'self'; style-src 'self'; "
    "img-src 'self'; connect-src 'self'; base-uri 'none'; form-action 'none'; "
    "frame-ancestors 'none'\r\n"
    "X-Content-Type-Options: nosniff\r\n"
    "X-Frame-Options: DENY\r\n"
    "Referrer-Policy: no-referrer\r\n"
    "Cross-Origin-Resource-Policy: same-origin\r\n";

constexpr std::string_view kJson = "application/json";

std::string_view Embedded(const unsigned char* data, unsigned long size) {
  return {reinterpret_cast<const char*>(data), static_cast<std::size_t>(size)};
}

struct Asset {
  std::string_view path, type;
  std::string_view body;
};

const char* Reason(int code) {
  switch (code) {
    case 200:
      return "OK";
    case 400:
      return "Bad Request";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 408:
      return "Request Timeout";
    case 413:
      return "Content Too Large";
    case 431:
      return "Request Header Fields Too Large";
    case 500:
      return "Internal Server Error";
    case 503:
      return "Service Unavailable";
    default:
      return "Error";
  }
}

// Civetweb reads a request into a buffer of this size; our own limit (max_request_bytes, 413)
// is checked on the parsed request, so that a request over it but within the buffer gets a
// clear answer. Longer ones Civetweb itself refuses (400, "Malformed message").
std::size_t CivetwebBufferBytes(const ServerOptions& o) {
  return std::clamp<std::size_t>(4 * o.max_request_bytes, 32 * 1024, 256 * 1024);
}

// Bytes of the request line and headers as received (give or take the separators).
std::size_t RequestBytes(const mg_request_info* ri) {
  auto len = [](const char* p) { return p != nullptr ? std::strlen(p) : 0; };
  std::size_t n = len(ri->request_method) + len(ri->request_uri) + len(ri->query_string) +
                  len(ri->http_version) + 16;
  for (int i = 0; i < ri->num_headers; ++i)
    n += len(ri->http_headers[i].name) + len(ri->http_headers[i].value) + 4;
  return n;
}

// Civetweb's callbacks reach the server through the context's user data.
StatusServer* ServerOf(const mg_context* ctx) {
  return static_cast<StatusServer*>(mg_get_user_data(ctx));
}

}  // namespace

// One worker's buffers: copies of the published values and the response being rendered.
struct StatusServer::Worker {
  status::Snapshot snapshot;
  status::History history;
  status::TopView top_view;
  std::span<char> out;
  std::atomic<std::uint64_t> allocations{0};  // by this worker's thread since it started
};

ServerOptions ServerOptionsFromConfig(const config::Config& c) {
  ServerOptions o;
  o.bind_address = c.web.bind_address;
  o.port = static_cast<std::uint16_t>(c.web.port);
  o.threads = static_cast<std::uint32_t>(c.web.threads);
  o.max_request_bytes = static_cast<std::size_t>(c.web.max_request_bytes);
  o.request_timeout_ms = static_cast<std::uint32_t>(c.web.request_timeout_ms);
  return o;
}

StatusServer::~StatusServer() { Stop(); }

std::size_t StatusServer::RequiredBytes(const ServerOptions& o) noexcept {
  const alloc::CheckedSize per_worker = alloc::CheckedSize(sizeof(Worker)) + alignof(Worker) +
                                        MaxResponseBytes() + alignof(std::max_align_t);
  return (per_worker * alloc::CheckedSize(o.threads)).value();
}

std::size_t StatusServer::HeapBoundBytes(const ServerOptions& o) noexcept {
  // Civetweb 1.15 allocates its context (about 16 KiB with the option table) and per worker a
  // connection (about 4 KiB) with a request buffer of max_request_size; 64 KiB covers the rest
  // (listening sockets, the pthread bookkeeping of its threads, error texts).
  const alloc::CheckedSize per_worker = alloc::CheckedSize(CivetwebBufferBytes(o)) + 8 * 1024;
  return (per_worker * alloc::CheckedSize(o.threads) + 80 * 1024).value();
}

Status StatusServer::AddToPlan(const ServerOptions& o, alloc::MemoryPlan& plan) {
  if (Status s = plan.Add(kBufferLine, RequiredBytes(o),
                          "web.threads x (copies of the published status, history and top "
                          "view + the largest response)");
      !s.ok())
    return s;
  return plan.AddHeapBound(kHeapLine, HeapBoundBytes(o),
                           "Civetweb: context + web.threads x (connection + "
                           "web.max_request_bytes)");
}

Status StatusServer::Start(const ServerOptions& o, alloc::MemoryPlan& plan,
                           const Sources& sources) {
  if (context_ != nullptr)
    return Status::Error(ErrorCode::kFailedPrecondition, "status server: already started");
  if (sources.snapshot == nullptr || sources.history == nullptr || sources.top_view == nullptr)
    return Status::Error(ErrorCode::kInvalidArgument, "status server: a source is missing");
  alloc::Arena* arena = plan.Get(kBufferLine);
  if (arena == nullptr)
    return Status::Error(ErrorCode::kFailedPrecondition, "status server: no memory-plan line %s",
                         kBufferLine);
  options_ = o;
  sources_ = sources;
  Result<void*> raw = arena->Allocate(sizeof(Worker) * o.threads, alignof(Worker));
  if (!raw.ok()) return raw.status();
  auto* first = static_cast<Worker*>(raw.value());
  for (std::uint32_t i = 0; i < o.threads; ++i) {
    Worker* w = new (first + i) Worker();
    Result<std::span<char>> out = arena->AllocateArray<char>(MaxResponseBytes());
    if (!out.ok()) return out.status();
    w->out = out.value();
  }
  workers_ = {first, o.threads};
  workers_taken_.store(0);

  char ports[96], threads[16], request_bytes[24], timeout[24];
  if (o.bind_address.find(':') != std::string::npos) {
    std::snprintf(ports, sizeof ports, "[%s]:%u", o.bind_address.c_str(), unsigned{o.port});
  } else {
    std::snprintf(ports, sizeof ports, "%s:%u", o.bind_address.c_str(), unsigned{o.port});
  }
  std::snprintf(threads, sizeof threads, "%u", o.threads);
  std::snprintf(request_bytes, sizeof request_bytes, "%zu", CivetwebBufferBytes(o));
  std::snprintf(timeout, sizeof timeout, "%u", o.request_timeout_ms);
  const char* civet_options[] = {"listening_ports",
                                 ports,
                                 "num_threads",
                                 threads,
                                 "max_request_size",
                                 request_bytes,
                                 "request_timeout_ms",
                                 timeout,
                                 "enable_keep_alive",
                                 "no",
                                 "listen_backlog",
                                 "512",
                                 "connection_queue",
                                 "64",
                                 "tcp_nodelay",
                                 "1",
                                 nullptr};

  mg_callbacks callbacks{};
  callbacks.begin_request = [](mg_connection* conn) -> int {
    return ServerOf(mg_get_context(conn))->Handle(conn);
  };
  callbacks.init_thread = [](const mg_context* ctx, int thread_type) -> void* {
    // The status never competes with the mission for the CPU: Civetweb's threads (master and
    // workers) run at the lowest priority (Linux: a thread's own nice value).
    errno = 0;
    if (setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 19) != 0 && errno != 0)
      ServerOf(ctx)->MarkLowPriorityFailed();
    if (thread_type != 1) return nullptr;  // 1: a worker thread
    return ServerOf(ctx)->TakeWorker();
  };
  callbacks.http_error = [](mg_connection* conn, int code, const char* message) -> int {
    // Civetweb's own refusals (a malformed or oversized request): our headers, a JSON body.
    char storage[256];
    TextBuffer body(storage);
    JsonWriter w(body);
    w.BeginObject();
    w.String("error", message != nullptr ? std::string_view(message).substr(0, 160) : "");
    w.EndObject();
    const mg_request_info* ri = mg_get_request_info(conn);
    const bool head = ri != nullptr && ri->request_method != nullptr &&
                      std::string_view(ri->request_method) == "HEAD";
    ServerOf(mg_get_context(conn))
        ->Answer(conn, code, kJson, body.ok() ? body.view() : R"({"error":""})", head, true);
    return 0;
  };
  callbacks.log_message = [](const mg_connection* conn, const char*) -> int {
    // Civetweb's error log (a client gone mid-answer, accept failures): counted and shown in
    // the server's figures, not printed per request.
    ServerOf(mg_get_context(conn))->CountLogMessage();
    return 1;
  };
  mg_init_library(0);
  char error[256] = "";
  mg_init_data init{};
  init.callbacks = &callbacks;
  init.user_data = this;
  init.configuration_options = civet_options;
  mg_error_data error_data{};
  error_data.text = error;
  error_data.text_buffer_size = sizeof error;
  context_ = mg_start2(&init, &error_data);
  if (context_ == nullptr) {
    mg_exit_library();
    for (Worker& w : workers_) w.~Worker();
    workers_ = {};
    return Status::Error(ErrorCode::kUnavailable, "status server: cannot listen on %s: %s", ports,
                         error[0] != '\0' ? error : "Civetweb refused to start");
  }
  mg_server_port bound[2]{};
  const int n = mg_get_server_ports(context_, 2, bound);
  port_ = n > 0 ? static_cast<std::uint16_t>(bound[0].port) : o.port;
  return Status::Ok();
}

void StatusServer::Stop() noexcept {
  if (context_ == nullptr) return;
  mg_stop(context_);
  mg_exit_library();  // Civetweb's global state (balanced with Start's mg_init_library)
  context_ = nullptr;
  for (Worker& w : workers_) w.~Worker();
  workers_ = {};
}

StatusServer::Worker* StatusServer::TakeWorker() noexcept {
  const std::uint32_t i = workers_taken_.fetch_add(1);
  return i < workers_.size() ? &workers_[i] : nullptr;
}

ServerCounters StatusServer::Counters() const noexcept {
  ServerCounters c;
  c.threads = options_.threads;
  c.requests = requests_.load(std::memory_order_relaxed);
  c.errors = errors_.load(std::memory_order_relaxed);
  c.not_ready = not_ready_.load(std::memory_order_relaxed);
  c.too_large = too_large_.load(std::memory_order_relaxed);
  c.log_messages = log_messages_.load(std::memory_order_relaxed);
  c.low_priority = !low_priority_failed_.load(std::memory_order_relaxed);
  for (const Worker& w : workers_)
    c.heap_allocations += w.allocations.load(std::memory_order_relaxed);
  return c;
}

void StatusServer::Count(int code) noexcept {
  requests_.fetch_add(1, std::memory_order_relaxed);
  if (code >= 400) errors_.fetch_add(1, std::memory_order_relaxed);
  if (code == 503) not_ready_.fetch_add(1, std::memory_order_relaxed);
  if (code == 413) too_large_.fetch_add(1, std::memory_order_relaxed);
}

int StatusServer::Answer(mg_connection* conn, int code, std::string_view type,
                         std::string_view body, bool head, bool no_store,
                         std::string_view extra_header) noexcept {
  Count(code);
  char header[1024];
  const int n = std::snprintf(
      header, sizeof header,
      "HTTP/1.1 %d %s\r\nContent-Type: %.*s\r\nContent-Length: %zu\r\nCache-Control: %s\r\n"
      "%.*s%.*sConnection: close\r\n\r\n",
      code, Reason(code), static_cast<int>(type.size()), type.data(), body.size(),
      no_store ? "no-store" : "no-cache", static_cast<int>(kSecurityHeaders.size()),
      kSecurityHeaders.data(), static_cast<int>(extra_header.size()), extra_header.data());
  if (n > 0 && static_cast<std::size_t>(n) < sizeof header) {
    if (mg_write(conn, header, static_cast<std::size_t>(n)) > 0 && !head && !body.empty())
      mg_write(conn, body.data(), body.size());
  }
  return code;
}

int StatusServer::Handle(mg_connection* conn) noexcept {
  const int code = Serve(conn);
  // Civetweb allocates per request on this thread (a copy of the Host header, freed after);
  // the count is shown as the server's own, apart from the mission's.
  if (auto* w = static_cast<Worker*>(mg_get_thread_pointer(conn)); w != nullptr)
    w->allocations.store(alloc::ThreadAllocationCounts().allocations, std::memory_order_relaxed);
  return code;
}

int StatusServer::Serve(mg_connection* conn) noexcept {
  const mg_request_info* ri = mg_get_request_info(conn);
  const std::string_view method = ri->request_method != nullptr ? ri->request_method : "";
  const std::string_view path = ri->local_uri != nullptr ? ri->local_uri : "";
  const bool head = method == "HEAD";
  if (method != "GET" && !head) {
    return Answer(conn, 405, kJson, R"({"error":"only GET and HEAD are served"})", false, true,
                  "Allow: GET, HEAD\r\n");
  }
  // Civetweb keeps the first MG_MAX_HEADERS headers and drops the rest, so a request that
  // reached the limit may have had more (and be longer than it looks): refused too.
  if (RequestBytes(ri) > options_.max_request_bytes || ri->num_headers >= MG_MAX_HEADERS) {
    return Answer(conn, 413, kJson, R"({"error":"request headers over web.max_request_bytes"})",
                  head, true);
  }
  const char* transfer = mg_get_header(conn, "Transfer-Encoding");
  if (ri->content_length > 0 || transfer != nullptr) {
    return Answer(conn, 413, kJson, R"({"error":"requests with a body are refused"})", head, true);
  }
  static const Asset kAssets[] = {
      {"/", "text/html; charset=utf-8",
       Embedded(glossy_web_index_html, glossy_web_index_html_size)},
      {"/index.html", "text/html; charset=utf-8",
       Embedded(glossy_web_index_html, glossy_web_index_html_size)},
      {"/app.js", "text/javascript; charset=utf-8",
       Embedded(glossy_web_app_js, glossy_web_app_js_size)},
      {"/style.css", "text/css; charset=utf-8",
       Embedded(glossy_web_style_css, glossy_web_style_css_size)},
      {"/chart.js", "text/javascript; charset=utf-8",
       Embedded(glossy_web_chart_js, glossy_web_chart_js_size)},
      {"/favicon.ico", "image/svg+xml",
       Embedded(glossy_web_favicon_svg, glossy_web_favicon_svg_size)},
      {"/api/schema", "application/schema+json",
       Embedded(glossy_web_schema_json, glossy_web_schema_json_size)},
  };
  for (const Asset& a : kAssets) {
    if (path == a.path) return Answer(conn, 200, a.type, a.body, head, path == "/api/schema");
  }
  const bool status = path == "/api/status", metrics = path == "/metrics",
             history = path == "/api/history", map = path == "/api/map";
  if (!status && !metrics && !history && !map) {
    return Answer(conn, 404, kJson, R"({"error":"no such resource"})", head, true);
  }
  auto* w = static_cast<Worker*>(mg_get_thread_pointer(conn));
  if (w == nullptr) {
    return Answer(conn, 503, kJson, R"({"error":"no worker buffer"})", head, true);
  }
  TextBuffer out(w->out);
  bool published = false;
  if (status || metrics) {
    published = sources_.snapshot->TryRead(w->snapshot);
    if (published) {
      const ServerCounters counters = Counters();
      if (status) {
        JsonWriter json(out);
        RenderStatus(w->snapshot, counters, json);
      } else {
        RenderMetrics(w->snapshot, counters, out);
      }
    }
  } else if (history) {
    published = sources_.history->TryRead(w->history);
    if (published) {
      JsonWriter json(out);
      RenderHistory(w->history, json);
    }
  } else {
    published = sources_.top_view->TryRead(w->top_view);
    if (published) {
      JsonWriter json(out);
      RenderTopView(w->top_view, json);
    }
  }
  if (!published) {
    return Answer(conn, 503, kJson, R"({"error":"nothing published yet"})", head, true);
  }
  if (!out.ok()) {
    return Answer(conn, 500, kJson, R"({"error":"the response did not fit its buffer"})", head,
                  true);
  }
  return Answer(conn, 200, metrics ? "text/plain; version=0.0.4; charset=utf-8" : kJson, out.view(),
                head, true);
}

}  // namespace glossy::web

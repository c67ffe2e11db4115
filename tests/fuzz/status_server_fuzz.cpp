// SPDX-License-Identifier: MIT
// libFuzzer target: the status server's request handling, through Civetweb with our handlers.
// One server listens on 127.0.0.1 (a free port) for the whole run, with published values so
// that every resource renders; each input is the bytes of one connection, sent and then the
// sending side shut, so that an incomplete request ends at once instead of at the timeout.
// A finding: the server does not answer or close within 5 s, an answer that is not an HTTP/1.1
// status line, a 500, a server that stops accepting, or what ASan and UBSan see in our handlers.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>

#include "alloc/memory_plan.hpp"
#include "status/history.hpp"
#include "status/publisher.hpp"
#include "status/snapshot.hpp"
#include "web/status_server.hpp"

namespace {

using glossy::status::History;
using glossy::status::Publisher;
using glossy::status::Snapshot;
using glossy::status::TopView;

struct Fixture {
  glossy::alloc::MemoryPlan plan;
  Publisher<Snapshot> snapshot;
  Publisher<History> history;
  Publisher<TopView> top_view;
  glossy::web::StatusServer server;
  std::uint16_t port = 0;
};

Fixture* g = nullptr;

[[noreturn]] void Finding(const char* what) {
  std::fprintf(stderr, "status_server_fuzz: %s\n", what);
  __builtin_trap();
}

// A connection to the server; retried when interrupted or while the system is out of
// ephemeral ports (every input leaves one in TIME_WAIT: the fuzzer closes its side first).
int Connect() {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(g->port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  for (int attempt = 0; attempt < 500; ++attempt) {
    const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) Finding("socket() failed");
    if (connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0) return fd;
    const int e = errno;
    close(fd);
    // EINTR: libFuzzer's timers interrupt; out of ports: the kernel's, not the server's.
    if (e != EADDRNOTAVAIL && e != EAGAIN && e != EINTR) {
      std::fprintf(stderr, "status_server_fuzz: connect: %s\n", std::strerror(e));
      Finding("the server no longer accepts connections");
    }
    timespec ts{0, 10000000};
    nanosleep(&ts, nullptr);
  }
  Finding("no connection within 5 s (ephemeral ports exhausted)");
}

// One connection: sends `data`, shuts the sending side, reads the answer. Returns its status
// code, or 0 when the server closed without one.
int Exchange(const std::uint8_t* data, std::size_t size) {
  const int fd = Connect();
  // Send what the server takes; it may close early (a refusal), which ends the sending.
  for (std::size_t sent = 0; sent < size;) {
    const ssize_t n = send(fd, data + sent, size - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    sent += static_cast<std::size_t>(n);
  }
  shutdown(fd, SHUT_WR);
  static char answer[1 << 20];
  std::size_t got = 0;
  timespec t0{};
  clock_gettime(CLOCK_MONOTONIC, &t0);
  for (;;) {
    timespec t1{};
    clock_gettime(CLOCK_MONOTONIC, &t1);
    if (t1.tv_sec - t0.tv_sec > 5) Finding("no complete answer within 5 s");
    pollfd p{fd, POLLIN, 0};
    const int ready = poll(&p, 1, 5000);
    if (ready < 0 && errno == EINTR) continue;  // the deadline below still holds
    if (ready <= 0) Finding("no answer and no close within 5 s");
    const ssize_t n = recv(fd, answer + got, sizeof answer - got, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno == ECONNRESET) break;  // Civetweb may reset after a refusal
    if (n <= 0) break;
    got += static_cast<std::size_t>(n);
    if (got == sizeof answer) break;  // the largest answer (the map) is far below
  }
  // Close with a reset: no TIME_WAIT left behind for every input.
  linger l{1, 0};
  setsockopt(fd, SOL_SOCKET, SO_LINGER, &l, sizeof l);
  close(fd);
  if (got == 0) return 0;  // closed without an answer (Civetweb does for some garbage)
  if (got < 12 || std::memcmp(answer, "HTTP/1.1 ", 9) != 0 || answer[9] < '1' || answer[9] > '5' ||
      answer[10] < '0' || answer[10] > '9' || answer[11] < '0' || answer[11] > '9')
    Finding("an answer that does not begin with an HTTP/1.1 status line");
  const int code = (answer[9] - '0') * 100 + (answer[10] - '0') * 10 + (answer[11] - '0');
  if (code == 500) Finding("a 500 (internal error)");
  return code;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)Exchange(data, size);
  return 0;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  g = new Fixture();
  glossy::web::ServerOptions o;
  o.bind_address = "127.0.0.1";
  o.port = 0;
  o.threads = 2;
  o.request_timeout_ms = 1000;
  if (!glossy::web::StatusServer::AddToPlan(o, g->plan).ok() ||
      !g->plan.Reserve(std::size_t{1} << 30, false).ok())
    Finding("memory plan");
  // Published values, so that /api/status, /metrics, /api/history and /api/map render.
  auto s = std::make_unique<Snapshot>();
  s->mission.target_submaps = 25;
  g->snapshot.Publish(*s);
  auto h = std::make_unique<History>();
  h->count = 3;
  g->history.Publish(*h);
  auto t = std::make_unique<TopView>();
  t->nx = t->ny = 4;
  t->cell_m = 1;
  t->occupied[5] = 7;
  g->top_view.Publish(*t);
  if (!g->server.Start(o, g->plan, {&g->snapshot, &g->history, &g->top_view}).ok())
    Finding("the server did not start on 127.0.0.1");
  g->port = g->server.Port();
  // The fixture serves: a plain request renders the published status.
  static const char kGet[] = "GET /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
  if (Exchange(reinterpret_cast<const std::uint8_t*>(kGet), sizeof kGet - 1) != 200)
    Finding("GET /api/status is not answered 200");
  return 0;
}

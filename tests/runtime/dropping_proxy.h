#pragma once
// A UDP forwarder between a rig client and a rig server that drops server->client datagrams in a
// window of answers (fault injection: "dropped UDP packets").
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <thread>

namespace vsds::runtime::testing {

// Forwards datagrams between a client and a server, dropping server->client datagrams in a window.
class DroppingProxy {
 public:
  DroppingProxy(int server_port, uint64_t drop_from, uint64_t drop_count)
      : drop_from_(drop_from), drop_count_(drop_count) {
    front_ = socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    bind(front_, reinterpret_cast<sockaddr*>(&a), sizeof(a));
    socklen_t len = sizeof(a);
    getsockname(front_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    back_ = socket(AF_INET, SOCK_DGRAM, 0);
    a.sin_port = htons(uint16_t(server_port));
    connect(back_, reinterpret_cast<sockaddr*>(&a), sizeof(a));
    thread_ = std::thread([this] { Run(); });
  }
  ~DroppingProxy() {
    stop_ = true;
    thread_.join();
    close(front_);
    close(back_);
  }
  int port() const { return port_; }
  uint64_t dropped() const { return dropped_; }

 private:
  void Run() {
    uint8_t buf[512];
    sockaddr_in client{};
    socklen_t len = sizeof(client);
    uint64_t replies = 0;
    while (!stop_) {
      pollfd p[2] = {{front_, POLLIN, 0}, {back_, POLLIN, 0}};
      if (poll(p, 2, 10) <= 0) continue;
      if (p[0].revents & POLLIN) {
        len = sizeof(client);
        const ssize_t n =
            recvfrom(front_, buf, sizeof(buf), 0, reinterpret_cast<sockaddr*>(&client), &len);
        if (n > 0) send(back_, buf, size_t(n), 0);
      }
      if (p[1].revents & POLLIN) {
        const ssize_t n = recv(back_, buf, sizeof(buf), 0);
        if (n <= 0) continue;
        const uint64_t k = replies++;
        if (k >= drop_from_ && k < drop_from_ + drop_count_) {
          ++dropped_;
          continue;
        }
        sendto(front_, buf, size_t(n), 0, reinterpret_cast<sockaddr*>(&client), len);
      }
    }
  }
  int front_ = -1, back_ = -1, port_ = 0;
  uint64_t drop_from_, drop_count_;
  std::atomic<uint64_t> dropped_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace vsds::runtime::testing

#include "hashing/redis/cluster.hpp"

#include <hiredis/hiredis.h>

#include <algorithm>
#include <chrono>
#include <thread>

namespace seqloc::redis {

namespace {

using Clock = std::chrono::steady_clock;

Reply convert(const redisReply* r) {
  Reply out;
  switch (r->type) {
    case REDIS_REPLY_STRING:
      out.type = Reply::Type::String;
      out.str.assign(r->str, r->len);
      break;
    case REDIS_REPLY_STATUS:
      out.type = Reply::Type::Status;
      out.str.assign(r->str, r->len);
      break;
    case REDIS_REPLY_ERROR:
      out.type = Reply::Type::Error;
      out.str.assign(r->str, r->len);
      break;
    case REDIS_REPLY_INTEGER:
      out.type = Reply::Type::Integer;
      out.integer = r->integer;
      break;
    case REDIS_REPLY_ARRAY:
      out.type = Reply::Type::Array;
      out.elements.reserve(r->elements);
      for (std::size_t i = 0; i < r->elements; ++i) out.elements.push_back(convert(r->element[i]));
      break;
    default:
      break;
  }
  return out;
}

bool starts_with(const std::string& s, const char* prefix) {
  return s.compare(0, std::char_traits<char>::length(prefix), prefix) == 0;
}

// Errors a cluster gives while it is changing: the command is sent again later.
bool transient(const std::string& error) {
  return starts_with(error, "TRYAGAIN") || starts_with(error, "CLUSTERDOWN") ||
         starts_with(error, "LOADING") || starts_with(error, "MASTERDOWN");
}

void append(redisContext* ctx, const std::vector<std::string>& args) {
  std::vector<const char*> argv(args.size());
  std::vector<std::size_t> len(args.size());
  for (std::size_t i = 0; i < args.size(); ++i) argv[i] = args[i].data(), len[i] = args[i].size();
  redisAppendCommandArgv(ctx, static_cast<int>(args.size()), argv.data(), len.data());
}

bool flush(redisContext* ctx) {
  int done = 0;
  while (!done)
    if (redisBufferWrite(ctx, &done) != REDIS_OK) return false;
  return true;
}

}  // namespace

void parse_host_port(const std::string& text, std::string& host, int& port,
                     const std::string& what) {
  const auto colon = text.rfind(':');
  const std::string p = colon == std::string::npos ? "" : text.substr(colon + 1);
  if (colon == 0 || colon == std::string::npos || p.empty() || p.size() > 5 ||
      p.find_first_not_of("0123456789") != std::string::npos || std::stoi(p) < 1 ||
      std::stoi(p) > 65535)
    throw make_error(what, "'" + text + "' is not HOST:PORT");
  host = text.substr(0, colon);
  port = std::stoi(p);
}

std::vector<std::string> parse_node_list(const std::string& text, const std::string& what) {
  std::vector<std::string> out;
  std::size_t at = 0;
  while (at <= text.size()) {
    const std::size_t end = std::min(text.find_first_of(",+", at), text.size());
    const std::string item = text.substr(at, end - at);
    std::string host;
    int port = 0;
    parse_host_port(item, host, port, what);
    out.push_back(item);
    at = end + 1;
  }
  return out;
}

std::uint16_t Cluster::crc16(std::string_view data) {
  // CRC16-CCITT (XModem): polynomial 0x1021, initial 0, as the cluster spec.
  std::uint16_t crc = 0;
  for (const char c : data) {
    crc ^= static_cast<std::uint16_t>(static_cast<unsigned char>(c) << 8);
    for (int b = 0; b < 8; ++b)
      crc = static_cast<std::uint16_t>((crc & 0x8000) ? (crc << 1) ^ 0x1021 : crc << 1);
  }
  return crc;
}

std::uint16_t Cluster::slot_of(std::string_view key) {
  const auto open = key.find('{');
  if (open != std::string_view::npos) {
    const auto close = key.find('}', open + 1);
    if (close != std::string_view::npos && close > open + 1)
      key = key.substr(open + 1, close - open - 1);
  }
  return static_cast<std::uint16_t>(crc16(key) & 16383);
}

Cluster::Cluster(ClusterOptions options) : options_(std::move(options)) {
  if (options_.seeds.empty()) throw Error("redis cluster: no nodes given");
  slot_node_.fill(-1);
  for (const std::string& s : options_.seeds) {
    std::string host;
    int port = 0;
    parse_host_port(s, host, port, "redis cluster");
    node_index(host, port);
  }
  std::string problem;
  if (!refresh_slots(problem)) throw ClusterUnavailable(describe() + ": " + problem);
}

Cluster::~Cluster() {
  for (Node& n : nodes_) drop(n);
}

std::string Cluster::describe() const {
  std::string s = "redis cluster ";
  for (std::size_t i = 0; i < options_.seeds.size(); ++i) s += (i ? "," : "") + options_.seeds[i];
  return s;
}

int Cluster::node_index(const std::string& host, int port) {
  for (std::size_t i = 0; i < nodes_.size(); ++i)
    if (nodes_[i].host == host && nodes_[i].port == port) return static_cast<int>(i);
  nodes_.push_back(Node{host, port, nullptr});
  return static_cast<int>(nodes_.size() - 1);
}

bool Cluster::connect(Node& n, std::string& problem) {
  if (n.ctx) return true;
  const timeval tv{options_.timeout_ms / 1000, (options_.timeout_ms % 1000) * 1000};
  redisContext* c = redisConnectWithTimeout(n.host.c_str(), n.port, tv);
  if (!c || c->err) {
    problem = n.addr() + ": " + (c ? c->errstr : "cannot allocate a connection");
    if (c) redisFree(c);
    return false;
  }
  redisSetTimeout(c, tv);
  n.ctx = c;
  ++stats_.reconnects;
  return true;
}

void Cluster::drop(Node& n) {
  if (n.ctx) redisFree(n.ctx);
  n.ctx = nullptr;
}

bool Cluster::refresh_slots(std::string& problem) {
  ++stats_.slot_refreshes;
  // Ask the nodes that served slots first, then every other node known.
  std::vector<int> order;
  for (int s = 0; s < 16384; ++s)
    if (slot_node_[s] >= 0 && std::find(order.begin(), order.end(), slot_node_[s]) == order.end())
      order.push_back(slot_node_[s]);
  for (int i = 0; i < static_cast<int>(nodes_.size()); ++i)
    if (std::find(order.begin(), order.end(), i) == order.end()) order.push_back(i);
  std::vector<std::string> problems;
  for (const int i : order) {
    std::string p;
    if (!connect(nodes_[i], p)) {
      problems.push_back(p);
      continue;
    }
    auto* r = static_cast<redisReply*>(redisCommand(nodes_[i].ctx, "CLUSTER SLOTS"));
    if (!r) {
      problems.push_back(nodes_[i].addr() + ": " + nodes_[i].ctx->errstr);
      drop(nodes_[i]);
      continue;
    }
    const Reply slots = convert(r);
    freeReplyObject(r);
    if (slots.is_error()) {
      if (slots.str.find("cluster support disabled") != std::string::npos)
        throw Error(describe() + ": " + nodes_[i].addr() + " is not in cluster mode");
      problems.push_back(nodes_[i].addr() + ": " + slots.str);
      continue;
    }
    std::array<int, 16384> table;
    table.fill(-1);
    const std::string asked = nodes_[i].host;
    for (const Reply& range : slots.elements) {
      if (range.elements.size() < 3 || range.elements[2].elements.size() < 2) continue;
      const auto lo = range.elements[0].integer, hi = range.elements[1].integer;
      std::string host = range.elements[2].elements[0].str;
      if (host.empty() || host == "?") host = asked;
      const int node = node_index(host, static_cast<int>(range.elements[2].elements[1].integer));
      for (auto s = std::max(0LL, lo); s <= std::min(16383LL, hi); ++s) table[s] = node;
    }
    if (std::count(table.begin(), table.end(), -1) == 16384) {
      problems.push_back(nodes_[i].addr() + ": serves no slots (cluster not created?)");
      continue;
    }
    slot_node_ = table;
    return true;
  }
  problem = "no node answered CLUSTER SLOTS";
  for (const auto& p : problems) problem += "; " + p;
  return false;
}

std::vector<Reply> Cluster::run(const std::vector<std::vector<std::string>>& commands) {
  ++stats_.batches;
  stats_.commands += commands.size();
  std::vector<Reply> out(commands.size());
  std::vector<std::size_t> pending(commands.size());
  for (std::size_t i = 0; i < pending.size(); ++i) pending[i] = i;
  std::vector<int> ask(commands.size(), -1);  // ASK target, for the next try only
  const auto start = Clock::now();
  std::string problem;
  bool wait = false, refresh = false;
  for (int round = 0; !pending.empty(); ++round) {
    if (round > 0) {
      if (round == 1) ++stats_.retried_batches;
      const auto elapsed =
          std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - start).count();
      if (elapsed >= options_.retry_ms)
        throw ClusterUnavailable(describe() + ": " + problem + " (gave up after " +
                                 std::to_string(elapsed) + " ms)");
      if (wait) std::this_thread::sleep_for(std::chrono::milliseconds(std::min(5 * round, 50)));
      if (refresh) {
        std::string p;
        if (!refresh_slots(p)) problem = p;
      }
      wait = refresh = false;
    }
    std::vector<std::vector<std::size_t>> by_node(nodes_.size());
    std::vector<std::size_t> retry;
    for (const std::size_t i : pending) {
      if (commands[i].size() < 2) throw Error("redis cluster: a command without a key");
      const int node = ask[i] >= 0 ? ask[i] : slot_node_[slot_of(commands[i][1])];
      if (node < 0) {
        problem = "slot " + std::to_string(slot_of(commands[i][1])) + " is not served";
        retry.push_back(i);
        wait = refresh = true;
        continue;
      }
      by_node[node].push_back(i);
    }
    // Write every node's pipeline, then read the replies: the round trips overlap.
    std::vector<bool> sent(by_node.size(), false);
    for (std::size_t n = 0; n < by_node.size(); ++n) {
      if (by_node[n].empty()) continue;
      Node& node = nodes_[n];
      std::string p;
      if (!connect(node, p)) {
        problem = p;
        retry.insert(retry.end(), by_node[n].begin(), by_node[n].end());
        wait = refresh = true;
        continue;
      }
      for (const std::size_t i : by_node[n]) {
        if (ask[i] >= 0) append(node.ctx, {"ASKING"});
        append(node.ctx, commands[i]);
      }
      if (!flush(node.ctx)) {
        problem = node.addr() + ": " + node.ctx->errstr;
        drop(node);
        retry.insert(retry.end(), by_node[n].begin(), by_node[n].end());
        wait = refresh = true;
        continue;
      }
      sent[n] = true;
    }
    for (std::size_t n = 0; n < by_node.size(); ++n) {
      if (!sent[n]) continue;
      Node& node = nodes_[n];
      for (std::size_t at = 0; at < by_node[n].size(); ++at) {
        const std::size_t i = by_node[n][at];
        void* raw = nullptr;
        bool ok = true;
        if (ask[i] >= 0) {
          ok = redisGetReply(node.ctx, &raw) == REDIS_OK;
          if (raw) freeReplyObject(raw);
          raw = nullptr;
        }
        if (ok) ok = redisGetReply(node.ctx, &raw) == REDIS_OK && raw;
        if (!ok) {  // the node went away mid-batch: what it did not answer goes again
          problem = node.addr() + ": " + (node.ctx->errstr[0] ? node.ctx->errstr : "no reply");
          drop(node);
          retry.insert(retry.end(), by_node[n].begin() + static_cast<std::ptrdiff_t>(at),
                       by_node[n].end());
          wait = refresh = true;
          break;
        }
        Reply reply = convert(static_cast<redisReply*>(raw));
        freeReplyObject(raw);
        ask[i] = -1;
        if (reply.is_error() && (starts_with(reply.str, "MOVED ") || starts_with(reply.str, "ASK "))) {
          // "MOVED 3999 127.0.0.1:6381": the slot lives elsewhere (for good, or for this one
          // command while it migrates).
          const bool moved = reply.str[0] == 'M';
          const auto sp1 = reply.str.find(' '), sp2 = reply.str.find(' ', sp1 + 1);
          std::string host;
          int port = 0;
          parse_host_port(reply.str.substr(sp2 + 1), host, port, describe() + ": redirect");
          if (host.empty()) host = node.host;
          const int target = node_index(host, port);
          if (moved) {
            slot_node_[std::stoi(reply.str.substr(sp1 + 1, sp2 - sp1 - 1)) & 16383] = target;
            ++stats_.moved;
            refresh = true;  // one slot moved: others probably did too
          } else {
            ask[i] = target;
            ++stats_.ask;
          }
          problem = node.addr() + ": " + reply.str;
          retry.push_back(i);
          continue;
        }
        if (reply.is_error() && transient(reply.str)) {
          problem = node.addr() + ": " + reply.str;
          retry.push_back(i);
          wait = refresh = true;
          continue;
        }
        out[i] = std::move(reply);
      }
    }
    // node_index() may have grown nodes_ while reading; by_node is rebuilt next round.
    pending = std::move(retry);
  }
  return out;
}

std::vector<std::string> Cluster::masters() const {
  std::vector<std::string> out;
  for (int s = 0; s < 16384; ++s) {
    if (slot_node_[s] < 0) continue;
    const std::string a = nodes_[slot_node_[s]].addr();
    if (std::find(out.begin(), out.end(), a) == out.end()) out.push_back(a);
  }
  return out;
}

std::vector<Reply> Cluster::run_on_masters(const std::vector<std::string>& command) {
  std::vector<int> masters;
  for (int s = 0; s < 16384; ++s)
    if (slot_node_[s] >= 0 &&
        std::find(masters.begin(), masters.end(), slot_node_[s]) == masters.end())
      masters.push_back(slot_node_[s]);
  std::vector<Reply> out;
  for (const int m : masters) {
    std::string problem;
    Node& node = nodes_[m];
    if (!connect(node, problem)) throw ClusterUnavailable(describe() + ": " + problem);
    append(node.ctx, command);
    void* raw = nullptr;
    if (!flush(node.ctx) || redisGetReply(node.ctx, &raw) != REDIS_OK || !raw) {
      problem = node.addr() + ": " + node.ctx->errstr;
      drop(node);
      throw ClusterUnavailable(describe() + ": " + problem);
    }
    out.push_back(convert(static_cast<redisReply*>(raw)));
    freeReplyObject(raw);
  }
  return out;
}

}  // namespace seqloc::redis

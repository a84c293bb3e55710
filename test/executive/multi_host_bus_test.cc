// The NBV task on several hosts (issue 20 item 3). Inside the private
// network namespace the bus tests run in, the test makes a small LAN: a
// bridge, and four more network namespaces (each with its own hostname, a
// UTS namespace) joined to it by veth pairs, each with a multicast route to
// its LAN interface; the bus URL has ttl=1. This namespace, on the bridge
// itself, is the operator's workstation: the test's own bus and the sheriff
// live here. Nothing of it reaches the host's network: every interface made
// here is inside the private namespace or one of its children.
//
// First the LAN is checked: probes sent on host-a reach host-c and come back
// (also a chunked 3 MB payload), a ttl=0 bus stays on its own host, and a
// loopback-only service or route of one host is invisible from another.
// Then config/procman/multi_host.cfg runs as on a lab LAN: a keyed
// frontel-deputy (signed orders, allow-list of that file) on each host, one
// keyed frontel-sheriff on the workstation placing sim + sensor + tsdf on
// host-a, map + executive on host-b and the two scorer shards on host-c and
// host-d. The task completes without contact; each process runs where the
// file says; every SRP request is answered by exactly the two shards, with
// disjoint halves of its views; and an unsharded scorer on the workstation
// (its own request/result channels, onto which the test copies each request)
// gives exactly the merged shards' gain for every view on the same map
// version.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sched.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <arpa/inet.h>
#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "e2e/small_task_system.h"
#include "frontel/bus/bus.h"
#include "frontel/common/system_config.h"
#include "frontel/heartbeat_t.hpp"
#include "frontel/score_request_t.hpp"
#include "frontel/score_result_t.hpp"
#include "frontel/task_status_t.hpp"
#include "support/test_support.h"

namespace frontel::executive {
namespace {

namespace fs = std::filesystem;

constexpr char kBridge[] = "frontel-lan";
constexpr char kSubnet[] = "10.231.0.";  // hosts .1 .. .n, the workstation (bridge) .254
constexpr char kUrlTtl1[] = "udpm://239.255.76.67:7667?ttl=1&recv_buf_size=4194304";
constexpr char kUrlTtl0[] = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";
constexpr char kReferenceRequest[] = "SCORE_REQUEST_REFERENCE";
constexpr char kReferenceResult[] = "SCORE_RESULT_REFERENCE";

/// Runs a shell command; its exit status (-1 if it could not run).
int Shell(const std::string& command) {
  const int status = std::system(command.c_str());
  return status == -1 ? -1 : WEXITSTATUS(status);
}

/// A LAN of network namespaces inside this (private) one: a bridge here and
/// one namespace per host, each holding a veth pair's end as eth0.
class Lan {
 public:
  Lan() {
    ok_ = Shell(std::string("ip link add name ") + kBridge + " type bridge && ip link set " + kBridge +
                " up && ip addr add " + kSubnet + "254/24 dev " + kBridge +
                // The workstation's multicast goes to the LAN instead of loopback.
                " && ip route replace 224.0.0.0/4 dev " + kBridge) == 0;
  }

  /// Leaves this namespace as it was, loopback only, for the next test's
  /// isolation check: the veth pairs are deleted here (a namespace whose
  /// last process ended is torn down asynchronously, its veths with it).
  ~Lan() {
    for (auto& [name, host] : hosts_) {
      Shell("ip link del veth-" + name + " 2>/dev/null");
      host.holder->Signal(SIGKILL);
      host.holder->Wait(5.0);
    }
    Shell(std::string("ip link del ") + kBridge + " 2>/dev/null; ip route replace 224.0.0.0/4 dev lo");
    for (int i = 0; i < 500 && test::NetworkInterfaces() != std::vector<std::string>{"lo"}; ++i)
      usleep(10000);
  }

  bool ok() const { return ok_; }

  /// A host: a process holding new network and UTS namespaces (hostname
  /// `name`), eth0 on the bridge with address kSubnet + index, lo up, and
  /// multicast routed to eth0. False (with the reason on stderr) if it fails.
  bool AddHost(const std::string& name) {
    const int index = static_cast<int>(hosts_.size()) + 1;
    auto holder = std::make_unique<test::ChildProcess>(
        std::vector<std::string>{"unshare", "--net", "--uts", "sleep", "100000"});
    const std::string pid = std::to_string(holder->pid());
    // Wait until unshare has made the namespace (its net link differs from ours).
    const auto own = fs::read_symlink("/proc/self/ns/net");
    for (int i = 0; i < 200; ++i) {
      std::error_code error;
      const auto theirs = fs::read_symlink("/proc/" + pid + "/ns/net", error);
      if (!error && theirs != own && fs::read_symlink("/proc/" + pid + "/exe", error).filename() == "sleep")
        break;
      usleep(10000);
    }
    const std::string veth = "veth-" + name;
    const std::string address = kSubnet + std::to_string(index);
    const int status = Shell("ip link add name " + veth + " type veth peer name eth0 netns " + pid +
                             " && ip link set " + veth + " master " + kBridge + " && ip link set " + veth +
                             " up && nsenter -t " + pid + " -n -u sh -c 'hostname " + name +
                             " && ip link set lo up && ip link set eth0 up && ip addr add " + address +
                             "/24 dev eth0 && ip route add 224.0.0.0/4 dev eth0'");
    hosts_[name] = Host{std::move(holder), address};
    return status == 0;
  }

  /// argv run on `host` (in its network and UTS namespaces) with `env` set.
  std::vector<std::string> On(const std::string& host, const std::vector<std::string>& argv,
                              const std::vector<std::string>& env = {}) const {
    std::vector<std::string> out = {
        "nsenter", "-t", std::to_string(hosts_.at(host).holder->pid()), "-n", "-u", "--", "env"};
    out.insert(out.end(), env.begin(), env.end());
    out.insert(out.end(), argv.begin(), argv.end());
    return out;
  }

  /// A shell command line run on `host`.
  std::string OnShell(const std::string& host, const std::string& command) const {
    return "nsenter -t " + std::to_string(hosts_.at(host).holder->pid()) + " -n -u -- sh -c '" + command +
           "'";
  }

  const std::string& address(const std::string& host) const { return hosts_.at(host).address; }

  /// An fd of `host`'s network namespace (for setns), -1 if none.
  int NamespaceFd(const std::string& host) const {
    return open(("/proc/" + std::to_string(hosts_.at(host).holder->pid()) + "/ns/net").c_str(), O_RDONLY);
  }

 private:
  struct Host {
    std::unique_ptr<test::ChildProcess> holder;
    std::string address;
  };
  bool ok_ = false;
  std::map<std::string, Host> hosts_;
};

std::unique_ptr<Lan> MakeLan(const std::vector<std::string>& hosts) {
  auto lan = std::make_unique<Lan>();
  if (!lan->ok()) {
    ADD_FAILURE() << "cannot make the bridge " << kBridge;
    return nullptr;
  }
  for (const auto& h : hosts) {
    if (!lan->AddHost(h)) {
      ADD_FAILURE() << "cannot make the namespace of " << h;
      return nullptr;
    }
  }
  return lan;
}

std::string Bin(const std::string& program) { return test::BinaryDir() + "/bin/" + program; }

/// Switches this thread into another network namespace for a scope (sockets
/// made meanwhile belong to that namespace), and back.
class InNamespace {
 public:
  explicit InNamespace(int fd) : own_(open("/proc/thread-self/ns/net", O_RDONLY)) {
    ok_ = own_ >= 0 && fd >= 0 && setns(fd, CLONE_NEWNET) == 0;
    if (fd >= 0) close(fd);
  }
  ~InNamespace() {
    if (own_ >= 0) {
      if (setns(own_, CLONE_NEWNET) != 0) std::abort();  // the test would go on in the wrong namespace
      close(own_);
    }
  }
  bool ok() const { return ok_; }

 private:
  int own_;
  bool ok_ = false;
};

/// connect() to address:port over TCP; 0 on success, else errno.
int ConnectTcp(const std::string& address, int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return errno;
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(static_cast<uint16_t>(port));
  inet_pton(AF_INET, address.c_str(), &to.sin_addr);
  const int result = connect(fd, reinterpret_cast<const sockaddr*>(&to), sizeof(to)) == 0 ? 0 : errno;
  close(fd);
  return result;
}

TEST(MultiHostBus, TheBridgeCarriesMulticastBetweenHostsThatStaySeparate) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  auto lan = MakeLan({"host-a", "host-b", "host-c"});
  ASSERT_TRUE(lan);
  const std::string config = "FRONTEL_CONFIG=" + test::SourceDir() + "/config/system.yaml";

  // Each host has its own name, address and routes.
  EXPECT_EQ(
      Shell(lan->OnShell("host-c", "test \"$(hostname)\" = host-c && ip -4 addr show dev eth0 | grep -q " +
                                       lan->address("host-c") + "/24")),
      0);

  {  // A probe published on host-a reaches host-c, and its answer comes back; so does a 3 MB chunked one.
    test::ChildProcess echo(lan->On("host-c", {Bin("frontel-bustool"), "echo", "--for", "20"},
                                    {config, std::string("LCM_DEFAULT_URL=") + kUrlTtl1}));
    sleep(1);
    test::ChildProcess ping(lan->On("host-a",
                                    {Bin("frontel-bustool"), "ping", "--count", "20", "--large", "3000000"},
                                    {config, std::string("LCM_DEFAULT_URL=") + kUrlTtl1}));
    EXPECT_EQ(ping.Wait(60.0), 0) << "probes from host-a were not all answered by host-c";
    // A ttl=0 bus stays on its host: host-c's echo never hears host-a's probes.
    test::ChildProcess local(lan->On("host-a", {Bin("frontel-bustool"), "ping", "--count", "1"},
                                     {config, std::string("LCM_DEFAULT_URL=") + kUrlTtl0}));
    EXPECT_EQ(local.Wait(60.0), 1) << "a ttl=0 probe from host-a was answered from another host";
    echo.Signal(SIGTERM);
    echo.Wait(10.0);
  }
  {  // ... while on its own host a ttl=0 bus works.
    test::ChildProcess echo(lan->On("host-a", {Bin("frontel-bustool"), "echo", "--for", "20"},
                                    {config, std::string("LCM_DEFAULT_URL=") + kUrlTtl0}));
    sleep(1);
    test::ChildProcess ping(lan->On("host-a", {Bin("frontel-bustool"), "ping", "--count", "5"},
                                    {config, std::string("LCM_DEFAULT_URL=") + kUrlTtl0}));
    EXPECT_EQ(ping.Wait(60.0), 0) << "ttl=0 probes on host-a went unanswered on host-a";
    echo.Signal(SIGTERM);
    echo.Wait(10.0);
  }

  // A route to loopback on host-a exists there only.
  ASSERT_EQ(Shell(lan->OnShell("host-a", "ip route add 10.99.0.0/24 dev lo")), 0);
  EXPECT_EQ(Shell(lan->OnShell("host-a", "ip route get 10.99.0.1 | grep -q \"dev lo\"")), 0);
  EXPECT_NE(Shell(lan->OnShell("host-c", "ip route get 10.99.0.1 >/dev/null 2>&1")), 0)
      << "host-c can route to host-a's loopback-only network";

  // A TCP service on host-a's 127.0.0.1 answers there, and nowhere else
  // (not on host-c's loopback, not at host-a's LAN address).
  constexpr int kPort = 47123;
  int listener = -1;
  {
    InNamespace on_a(lan->NamespaceFd("host-a"));
    ASSERT_TRUE(on_a.ok()) << "setns into host-a";
    listener = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in at{};
    at.sin_family = AF_INET;
    at.sin_port = htons(kPort);
    at.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(bind(listener, reinterpret_cast<const sockaddr*>(&at), sizeof(at)), 0) << errno;
    ASSERT_EQ(listen(listener, 4), 0);
    EXPECT_EQ(ConnectTcp("127.0.0.1", kPort), 0) << "host-a cannot reach its own loopback service";
  }
  {
    InNamespace on_c(lan->NamespaceFd("host-c"));
    ASSERT_TRUE(on_c.ok()) << "setns into host-c";
    EXPECT_EQ(ConnectTcp("127.0.0.1", kPort), ECONNREFUSED) << "host-c reached host-a's loopback service";
    EXPECT_NE(ConnectTcp(lan->address("host-a"), kPort), 0)
        << "host-a's loopback service answered on the LAN";
  }
  EXPECT_EQ(ConnectTcp("127.0.0.1", kPort), ECONNREFUSED)
      << "the workstation reached host-a's loopback service";
  close(listener);
}

/// The run's files: the shared system.yaml (ttl=1, two shards), the
/// reference scorer's (unsharded, its own channels) and the key.
struct RunFiles {
  std::string dir, system_yaml, reference_yaml, key;
};

RunFiles PrepareRun() {
  RunFiles run;
  run.dir = testing::TempDir() + "/multi_host_bus_test";
  fs::remove_all(run.dir);
  fs::create_directories(run.dir);
  run.system_yaml = run.dir + "/system.yaml";
  test::WriteSmallTaskSystem(run.system_yaml);
  YAML::Node root = YAML::LoadFile(run.system_yaml);
  root["bus"]["lcm_url"] = kUrlTtl1;
  root["services"]["frontel-scorer"]["num_shards"] = 2;
  root["services"]["frontel-executive"]["score_shards"] = 2;
  std::ofstream(run.system_yaml) << root;
  root["services"]["frontel-scorer"]["num_shards"] = 1;
  root["channels"]["score_request"] = kReferenceRequest;
  root["channels"]["score_result"] = kReferenceResult;
  run.reference_yaml = run.dir + "/reference.yaml";
  std::ofstream(run.reference_yaml) << root;
  run.key = run.dir + "/procman.key";
  std::ofstream(run.key) << "frontel multi-host test key, 32+ bytes long";
  chmod(run.key.c_str(), 0600);
  return run;
}

/// The deputies, stopped with SIGTERM (which stops their commands first)
/// however the test ends; SIGKILL would leave their commands running.
struct Deputies {
  std::vector<std::unique_ptr<test::ChildProcess>> processes;
  /// True if every deputy exited 0 within 20 s.
  bool Stop() {
    bool clean = true;
    for (auto& d : processes) d->Signal(SIGTERM);
    for (auto& d : processes) clean = d->Wait(20.0) == 0 && clean;
    processes.clear();
    return clean;
  }
  ~Deputies() { Stop(); }
};

TEST(MultiHostBus, TheTaskRunsOnFourHostsAndTheShardsAnswerAsOneScorer) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const std::vector<std::string> hosts = {"host-a", "host-b", "host-c", "host-d"};
  auto lan = MakeLan(hosts);
  ASSERT_TRUE(lan);
  const RunFiles run = PrepareRun();
  const std::string src = test::SourceDir();
  const std::string cfg = src + "/config/procman/multi_host.cfg";

  const SystemConfig system = SystemConfig::LoadFile(run.system_yaml);
  ASSERT_EQ(system.EffectiveLcmUrl(), kUrlTtl1);
  Bus bus(system.EffectiveLcmUrl());
  std::map<std::string, std::set<std::string>> process_hosts;  // process -> hosts its heartbeats came from
  bus.Subscribe<heartbeat_t>(system.channels.heartbeat, [&](const heartbeat_t& h, const MessageInfo&) {
    process_hosts[h.process].insert(h.host);
  });
  std::map<int64_t, score_request_t> requests;
  std::map<int64_t, std::vector<score_result_t>> sharded, reference;
  bus.Subscribe<score_request_t>(
      system.channels.score_request, [&](const score_request_t& r, const MessageInfo&) {
        if (r.method != score_request_t::METHOD_SRP || requests.count(r.request_id)) return;
        requests[r.request_id] = r;
        bus.Publish(kReferenceRequest, r);  // the same request to the unsharded scorer
      });
  bus.Subscribe<score_result_t>(system.channels.score_result,
                                [&](const score_result_t& r, const MessageInfo&) {
                                  if (r.status == score_result_t::STATUS_OK)
                                    sharded[r.request_id].push_back(r);
                                });
  bus.Subscribe<score_result_t>(kReferenceResult, [&](const score_result_t& r, const MessageInfo&) {
    if (r.status == score_result_t::STATUS_OK) reference[r.request_id].push_back(r);
  });
  std::vector<task_status_t> statuses;
  bus.Subscribe<task_status_t>(system.channels.task_status,
                               [&](const task_status_t& s, const MessageInfo&) { statuses.push_back(s); });

  // A keyed deputy on each host, its own run folder, the shared system.yaml.
  Deputies deputies;
  for (const auto& h : hosts) {
    fs::create_directories(run.dir + "/" + h);
    deputies.processes.push_back(std::make_unique<test::ChildProcess>(lan->On(
        h, {Bin("frontel-deputy"), "--key", run.key, "--allow", cfg},
        {"FRONTEL_CONFIG=" + run.system_yaml, "FRONTEL_SCENE=" + src + "/config/scenes/test_small.yaml",
         "FRONTEL_TASK=" + src + "/test/executive/e2e/task_small.yaml", "FRONTEL_METHOD=srp",
         "FRONTEL_RUN_DIR=" + run.dir + "/" + h})));
  }
  // The unsharded reference scorer, on the workstation.
  test::ChildProcess reference_scorer({Bin("frontel-scorer"), "--config", run.reference_yaml});
  bus.SpinFor(1.0);
  test::ChildProcess sheriff({"env", "FRONTEL_CONFIG=" + run.system_yaml, Bin("frontel-sheriff"), cfg,
                              "--script", "task", "--exit-when-done", "--script-timeout", "300", "--no-table",
                              "--key", run.key});
  int status = -1;
  bus.SpinUntil(
      [&] {
        status = sheriff.Wait(0.0);
        return status >= 0;
      },
      330.0);
  bus.SpinFor(1.0);  // the last reference answers
  EXPECT_TRUE(deputies.Stop()) << "a deputy did not stop cleanly";
  reference_scorer.Signal(SIGTERM);
  reference_scorer.Wait(10.0);
  ASSERT_EQ(status, 0) << "the sheriff's script failed or timed out";

  // The task completed, its report on host-b, the tsdf's checkpoints on host-a.
  nlohmann::json report;
  for (const auto& entry : fs::directory_iterator(run.dir + "/host-b/reports")) {
    std::ifstream in(entry.path() / "report.json");
    if (in) report = nlohmann::json::parse(in);
  }
  ASSERT_FALSE(report.is_null()) << "no report.json under host-b's run folder";
  EXPECT_TRUE(report.at("finished").get<bool>()) << report.at("stop_reason");
  EXPECT_EQ(report.at("contacts"), 0);
  EXPECT_GE(report.at("per_iteration").size(), 2u) << report.at("stop_reason");
  ASSERT_FALSE(statuses.empty());
  EXPECT_EQ(statuses.back().state, task_status_t::STATE_DONE) << statuses.back().message;
  EXPECT_TRUE(fs::exists(run.dir + "/host-a/tsdf")) << "no tsdf checkpoints in host-a's run folder";
  EXPECT_FALSE(fs::exists(run.dir + "/host-b/tsdf"));
  EXPECT_TRUE(fs::exists(run.dir + "/host-b/map")) << "no map snapshots in host-b's run folder";

  // Each process ran where multi_host.cfg places it.
  const std::map<std::string, std::set<std::string>> expected = {
      {"frontel-sim", {"host-a"}},       {"frontel-sensor", {"host-a"}},
      {"frontel-tsdf", {"host-a"}},      {"frontel-map", {"host-b"}},
      {"frontel-executive", {"host-b"}}, {"frontel-deputy", {"host-a", "host-b", "host-c", "host-d"}}};
  for (const auto& [process, where] : expected) EXPECT_EQ(process_hosts[process], where) << process;
  // The shards on host-c and host-d, the reference on the workstation (this namespace's hostname).
  char workstation[256] = {};
  gethostname(workstation, sizeof(workstation) - 1);
  EXPECT_EQ(process_hosts["frontel-scorer"], (std::set<std::string>{"host-c", "host-d", workstation}));

  // Every SRP request: answered by the two shards (one per host) with
  // disjoint halves of the views, and their merged gains are exactly the
  // unsharded scorer's on the same map version.
  ASSERT_FALSE(requests.empty()) << "no SRP SCORE_REQUEST seen";
  int compared = 0;
  for (const auto& [id, request] : requests) {
    std::map<int, score_result_t> by_shard;
    for (const auto& r : sharded[id]) by_shard[r.shard_index] = r;  // a retry's answer replaces the first
    ASSERT_EQ(by_shard.size(), 2u) << "request " << id << " was not answered by both shards";
    std::vector<float> merged(static_cast<size_t>(request.num_views), -1.0f);
    std::set<std::string> scorer_hosts;
    for (const auto& [shard, r] : by_shard) {
      EXPECT_EQ(r.num_shards, 2);
      EXPECT_GT(r.num_views, 0) << "shard " << shard << " answered no view";
      EXPECT_EQ(r.map_version, by_shard.begin()->second.map_version) << "the shards scored different maps";
      scorer_hosts.insert(
          r.scorer_id.substr(r.scorer_id.find('@') + 1, r.scorer_id.find(':') - r.scorer_id.find('@') - 1));
      for (int i = 0; i < r.num_views; ++i) {
        const int v = r.view_indices[static_cast<size_t>(i)];
        ASSERT_TRUE(v >= 0 && v < request.num_views);
        EXPECT_EQ(merged[static_cast<size_t>(v)], -1.0f) << "view " << v << " answered by both shards";
        merged[static_cast<size_t>(v)] = r.gains[static_cast<size_t>(i)];
      }
    }
    EXPECT_EQ(scorer_hosts, (std::set<std::string>{"host-c", "host-d"})) << "request " << id;
    ASSERT_EQ(std::count(merged.begin(), merged.end(), -1.0f), 0) << "request " << id << ": views unanswered";
    ASSERT_FALSE(reference[id].empty()) << "the unsharded scorer did not answer request " << id;
    const score_result_t& whole = reference[id].front();
    ASSERT_EQ(whole.num_shards, 1);
    ASSERT_EQ(whole.num_views, request.num_views);
    if (whole.map_version != by_shard.begin()->second.map_version) {
      ADD_FAILURE() << "request " << id << ": the unsharded scorer scored map version " << whole.map_version
                    << ", the shards " << by_shard.begin()->second.map_version;
      continue;
    }
    int positive = 0, differ = 0;
    std::ostringstream first;
    for (int i = 0; i < whole.num_views; ++i) {
      const int v = whole.view_indices[static_cast<size_t>(i)];
      const float gain = whole.gains[static_cast<size_t>(i)];
      if (merged[static_cast<size_t>(v)] != gain && differ++ == 0) {
        first << "view " << v << ": shards " << merged[static_cast<size_t>(v)] << ", unsharded " << gain;
      }
      positive += gain > 0;
    }
    EXPECT_EQ(differ, 0) << "request " << id << ": " << differ << " of " << whole.num_views
                         << " gains differ from the unsharded scorer's, first " << first.str();
    EXPECT_GT(positive, 0) << "request " << id << ": every gain zero, nothing compared";
    ++compared;
  }
  EXPECT_GE(compared, 2) << "fewer than two requests compared";
  std::printf("multi_host_bus_test: %zu SRP requests, %d compared with the unsharded scorer\n",
              requests.size(), compared);
}

}  // namespace
}  // namespace frontel::executive

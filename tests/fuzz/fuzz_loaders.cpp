// Mutation fuzzing of the loaders that read what users and files hand in: `--set` strings
// (train::set_field), configuration JSON (cli::apply_json_config, what --config reads), a run's
// config.json (cli::read_run, what --resume and hyperx-eval read) and checkpoints
// (train::load_checkpoint). A deterministic driver: seeded mutations (bit flips, interesting
// bytes and numbers, insertions, deletions, duplicated and truncated ranges) of a seed corpus,
// so a failing case reproduces from the seed and its number.
//
//   hyperx_fuzz_loaders <corpus dir> <work dir> [seconds per loader = 20] [seed = 1] [cases]
//
// Each loader runs until its time is up (0: no limit) or it has run its number of cases
// (`cases`: one number for every loader, or four separated by commas, in the order --set,
// --config, config.json, checkpoint; default: no limit). A bound on the cases alone makes a
// run the same sequence of cases on every machine, however fast (what CTest runs).
//
// Every input must load or throw hyperx::Error. Anything else fails: another exception, a
// crash or a sanitizer report (the target is built with ASan and UBSan where the compiler has
// them), or a case that takes longer than 10 s (a hang). What loads must be usable: an accepted
// configuration passes the agent's checks or fails them with hyperx::Error, an accepted
// checkpoint trains one more iteration or stops with hyperx::Error. Half of the checkpoint
// cases get their checksum recomputed after the mutation, so the value checks behind it are
// exercised, not only the checksum.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <sstream>
#include <string>
#include <typeinfo>
#include <vector>

#include <unistd.h>

#include <hyperx/agent.hpp>

#include "cli.hpp"

namespace {

namespace fs = std::filesystem;
using namespace hyperx;

extern "C" void on_alarm(int) {
  const char msg[] = "fuzz: a case took longer than 10 s (a hang)\n";
  (void)!::write(2, msg, sizeof msg - 1);
  std::_Exit(3);
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
void write_file(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << bytes;
}

/// The seed corpus of one loader: every file of `dir`.
std::vector<std::string> corpus(const fs::path& dir) {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::vector<std::string> out;
  for (const fs::path& f : files) out.push_back(read_file(f));
  return out;
}

/// One to four random edits of `s`.
std::string mutate(std::string s, Rng& rng, bool text) {
  static const char* const numbers[] = {"0",
                                        "-1",
                                        "1e300",
                                        "1e12",
                                        "3.9",
                                        "nan",
                                        "-inf",
                                        "2.5",
                                        "1e-30",
                                        "65536",
                                        "\"4\"",
                                        "9223372036854775807",
                                        "18446744073709551616",
                                        "null",
                                        "[]",
                                        "[-1]",
                                        "true",
                                        "{}"};
  static const std::uint64_t words[] = {0,
                                        ~0ull,
                                        1ull << 62,
                                        1ull << 40,
                                        0x7ff8000000000000ull,
                                        0x7ff0000000000000ull,
                                        0xfff0000000000000ull,
                                        2,
                                        255};
  const int edits = 1 + int(rng.below(4));
  for (int k = 0; k < edits; ++k) {
    const std::size_t n = s.size();
    const auto at = [&](std::size_t m) { return m == 0 ? 0 : std::size_t(rng.below(m)); };
    switch (rng.below(text ? 8 : 7)) {
      case 0:  // flip a bit
        if (n) s[at(n)] ^= char(1 << rng.below(8));
        break;
      case 1:  // an interesting byte
        if (n) s[at(n)] = "\0\xff\x7f\x80-9.e,]\""[rng.below(11)];
        break;
      case 2: {  // insert bytes
        std::string ins(1 + rng.below(8), '\0');
        for (char& c : ins) c = char(rng.below(256));
        s.insert(at(n + 1), ins);
        break;
      }
      case 3:  // delete a range
        if (n) {
          const std::size_t a = at(n);
          s.erase(a, 1 + at(std::min<std::size_t>(64, n - a)));
        }
        break;
      case 4:  // duplicate a range
        if (n) {
          const std::size_t a = at(n);
          s.insert(at(n + 1), s.substr(a, 1 + at(std::min<std::size_t>(256, n - a))));
        }
        break;
      case 5:  // truncate
        s.resize(at(n + 1));
        break;
      case 6:  // an interesting 64-bit word (lengths, counts, NaN and infinity bits)
        if (n >= 8) {
          const std::uint64_t w = words[rng.below(std::size(words))];
          std::memcpy(s.data() + at(n - 7), &w, 8);
        }
        break;
      case 7: {  // text: replace a number (or any token start) by an interesting one
        std::size_t a = at(n + 1);
        while (a < n && !std::isdigit(static_cast<unsigned char>(s[a]))) ++a;
        std::size_t b = a;
        while (b < n && (std::isalnum(static_cast<unsigned char>(s[b])) || s[b] == '.')) ++b;
        s.replace(a, b - a, numbers[rng.below(std::size(numbers))]);
        break;
      }
    }
  }
  return s;
}

/// An archive's checksum computed again over its (mutated) bytes.
std::string reseal(std::string bytes) {
  if (bytes.size() < 8) return bytes;
  detail::Fnv1a sum;
  sum.feed(bytes.data(), bytes.size() - 8);
  std::memcpy(bytes.data() + bytes.size() - 8, &sum.hash, 8);
  return bytes;
}

struct Tally {
  long cases = 0, accepted = 0, rejected = 0;
};

/// Runs `load` on mutations of `seeds` until `seconds` have passed (0: no limit) or it has run
/// `max_cases` cases (0: no limit). Each case must return (accepted) or throw hyperx::Error
/// (rejected); anything else ends the program with the case that caused it.
Tally fuzz(const char* name, const std::vector<std::string>& seeds, double seconds, long max_cases,
           Rng& rng, bool text, const std::function<void(const std::string&)>& load) {
  Tally t;
  const auto start = std::chrono::steady_clock::now();
  const auto more = [&] {
    if (max_cases > 0 && t.cases >= max_cases) return false;
    return seconds <= 0 ||
           std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() <
               seconds;
  };
  while (more()) {
    const std::string input = t.cases < long(seeds.size())
                                  ? seeds[std::size_t(t.cases)]  // the seeds themselves first
                                  : mutate(seeds[std::size_t(rng.below(seeds.size()))], rng, text);
    ::alarm(10);
    try {
      load(input);
      ++t.accepted;
    } catch (const Error&) {
      ++t.rejected;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "fuzz %s: case %ld threw %s (not hyperx::Error): %s\n", name, t.cases,
                   typeid(e).name(), e.what());
      std::exit(1);
    }
    ::alarm(0);
    ++t.cases;
  }
  std::printf(
      "%-12s %7ld cases: %6ld accepted, %6ld rejected with hyperx::Error, 0 crashes, "
      "0 hangs, 0 other exceptions\n",
      name, t.cases, t.accepted, t.rejected);
  return t;
}

/// A small Treasure Mountain configuration: the preset's structure at test sizes.
train::AgentConfig small() {
  train::AgentConfig c = presets::treasure_mountain();
  for (const char* kv : {"num_processes=4",
                         "policy_num_steps=20",
                         "precollect_len=0",
                         "eval_interval=2",
                         "eval_tasks=2",
                         "save_interval=2",
                         "policy_layers=[8]",
                         "latent_dim=2",
                         "encoder_gru_hidden_size=8",
                         "reward_decoder_layers=[8]",
                         "state_decoder_layers=[8]",
                         "layers_rpf_prior=[8]",
                         "layers_rpf_predictor=[8]",
                         "rpf_output_dim=4",
                         "rpf_batch_size=8",
                         "vae_batch_num_trajs=2",
                         "size_vae_buffer=8",
                         "num_frames=400",
                         "ppo_num_minibatch=2",
                         "size_rpf_buffer=1000"})
    train::set_field(c, kv);
  return c;
}

/// An accepted configuration must pass the agent's checks or fail them with hyperx::Error.
void check_accepted(const train::AgentConfig& c) {
  train::check_ranges(c);
  c.validate();
}

/// The `cases` argument: one count for every loader, or one per loader separated by commas.
std::vector<long> case_limits(const char* arg, std::size_t loaders) {
  std::vector<long> out;
  std::stringstream in(arg);
  std::string item;
  while (std::getline(in, item, ',')) {
    char* end = nullptr;
    const long n = std::strtol(item.c_str(), &end, 10);
    if (item.empty() || *end != '\0' || n < 0) {
      std::fprintf(stderr, "fuzz: cases: '%s' is not a count (expected a number >= 0)\n",
                   item.c_str());
      std::exit(2);
    }
    out.push_back(n);
  }
  if (out.size() == 1) out.resize(loaders, out.front());
  if (out.size() != loaders) {
    std::fprintf(stderr, "fuzz: cases: %zu counts given, expected 1 or %zu\n", out.size(), loaders);
    std::exit(2);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s <corpus dir> <work dir> [seconds per loader] [seed] [cases]\n",
                 argv[0]);
    return 2;
  }
  const fs::path corpus_dir = argv[1], work = argv[2];
  const double seconds = argc > 3 ? std::atof(argv[3]) : 20;
  Rng rng(argc > 4 ? std::strtoull(argv[4], nullptr, 10) : 1);
  const std::vector<long> cases = case_limits(argc > 5 ? argv[5] : "0", 4);
  std::signal(SIGALRM, on_alarm);
  fs::create_directories(work);

  fuzz("--set", corpus(corpus_dir / "set"), seconds, cases[0], rng, true, [](const std::string& s) {
    train::AgentConfig c = presets::treasure_mountain();
    std::stringstream lines(s);
    std::string line;
    while (std::getline(lines, line))
      if (!line.empty()) train::set_field(c, line);
    check_accepted(c);
  });

  const fs::path json = work / "config_in.json";
  fuzz("--config", corpus(corpus_dir / "config"), seconds, cases[1], rng, true,
       [&](const std::string& s) {
         write_file(json, s);
         train::AgentConfig c = presets::treasure_mountain();
         cli::apply_json_config(c, json);
         check_accepted(c);
       });

  const fs::path run = work / "run";
  fs::create_directories(run);
  fuzz("config.json", corpus(corpus_dir / "run"), seconds, cases[2], rng, true,
       [&](const std::string& s) {
         write_file(run / "config.json", s);
         const cli::RunInfo r = cli::read_run(run);
         check_accepted(r.config);
       });

  // The checkpoint seeds: a small agent after 0, 2 and 5 iterations (written by this build, so
  // that the seeds always match the agent's layout).
  using A = HyperXAgent<env::TreasureMountain>;
  const fs::path ckpt = work / "checkpoint";
  std::vector<std::string> seeds;
  {
    A a(small(), 7);
    for (int it : {0, 2, 3}) {
      for (int k = 0; k < it; ++k) (void)a.iterate();
      train::save_checkpoint(a, ckpt);
      seeds.push_back(read_file(train::checkpoint_file(ckpt)));
    }
  }
  bool seal = false;
  fuzz("checkpoint", seeds, seconds, cases[3], rng, false, [&](const std::string& s) {
    seal = !seal;
    write_file(train::checkpoint_file(ckpt), seal ? reseal(s) : s);
    A b(small(), 7);
    train::load_checkpoint(b, ckpt);
    if (!b.done()) (void)b.iterate();  // what loads must train on (or stop with an Error)
  });
  return 0;
}

// hyperx-results: gathers the runs of hyperx-train below a folder into learning curves (mean
// and spread over seeds, one picture per environment) and a Markdown table per environment
// (one row per run: frames, wall time, the last evaluation's returns, success and strategy
// metrics). docs/results.md is written from its output.
//
//   hyperx-results --runs runs/results --out docs/results > tables.md
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <hyperx/core/error.hpp>
#include <hyperx/core/files.hpp>
#include <hyperx/train/fields.hpp>
#include <hyperx/train/presets.hpp>
#include <hyperx/viz/plot.hpp>

#include "cli.hpp"

namespace fs = std::filesystem;

namespace {

/// metrics.csv: the header and the rows, as numbers (NaN where a cell is empty).
struct Metrics {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;

  [[nodiscard]] int column(const std::string& name) const {
    const auto it = std::find(columns.begin(), columns.end(), name);
    return it == columns.end() ? -1 : int(it - columns.begin());
  }
  [[nodiscard]] std::vector<double> series(const std::string& name) const {
    std::vector<double> out;
    const int c = column(name);
    for (const auto& r : rows) out.push_back(c >= 0 && c < int(r.size()) ? r[std::size_t(c)] : NAN);
    return out;
  }
};

Metrics read_metrics(const fs::path& file) {
  std::ifstream in(file);
  hyperx::detail::require(bool(in), "cannot read '", file.string(), "'");
  Metrics m;
  std::string line;
  if (std::getline(in, line)) m.columns = hyperx::cli::split_csv(line);
  while (std::getline(in, line)) {
    std::vector<double> row;
    for (const std::string& c : hyperx::cli::split_csv(line))
      row.push_back(c.empty() ? NAN : std::stod(c));
    m.rows.push_back(row);
  }
  return m;
}

struct Run {
  fs::path dir;
  std::string env, method;
  std::string label;  ///< the method, and the fields that tell it from its other runs
  std::vector<hyperx::train::FieldInfo> fields;
  std::uint64_t seed = 0;
  Metrics metrics;
};

std::string fixed(double v, int digits = 2) {
  if (std::isnan(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string count(double v) {
  char buf[32];
  if (v >= 1e6)
    std::snprintf(buf, sizeof buf, "%.3gM", v / 1e6);
  else if (v >= 1e3)
    std::snprintf(buf, sizeof buf, "%.0fk", v / 1e3);
  else
    std::snprintf(buf, sizeof buf, "%.0f", v);
  return buf;
}

/// Labels each run with its method, followed by the fields (other than the budget) that differ
/// between runs of the same environment and method and that this run set away from the preset:
/// `hyperx` beside `hyperx rew_loss_coeff=0.01`. Such variants are drawn and listed apart.
void label_variants(std::vector<Run>& runs) {
  namespace train = hyperx::train;
  std::map<std::pair<std::string, std::string>, std::vector<Run*>> groups;
  for (Run& r : runs) groups[{r.env, r.method}].push_back(&r);
  for (auto& [key, group] : groups) {
    const std::vector<train::FieldInfo> preset =
        train::describe(hyperx::presets::by_name(key.first, key.second));
    for (Run* r : group) {
      std::string label = key.second;
      for (std::size_t i = 0; i < r->fields.size() && i < preset.size(); ++i) {
        const train::FieldInfo& f = r->fields[i];
        if (f.name == "num_frames" || f.value == preset[i].value) continue;
        bool varies = false;
        for (const Run* o : group) varies = varies || o->fields[i].value != f.value;
        if (varies) label += " " + f.name + "=" + f.value;
      }
      r->label = label;
    }
  }
}

/// The columns to report besides frames and wall time: returns per episode, success, strategy.
std::vector<std::string> reported(const Metrics& m) {
  std::vector<std::string> out;
  bool in_strategy = false;
  for (const std::string& c : m.columns) {
    if (c.rfind("return_ep", 0) == 0 || c.rfind("success_ep", 0) == 0) {
      out.push_back(c);
      in_strategy = true;
    } else if (c == "meta_return") {
      break;
    } else if (in_strategy && c.rfind("return_ci95", 0) != 0) {
      out.push_back(c);  // the strategy metrics sit between success and meta_return
    }
  }
  return out;
}

/// A run's table cell: the mean of `name` over its last `n` evaluations.
double recent_mean(const Metrics& m, const std::string& name, long long n) {
  const std::vector<double> v = m.series(name);
  const std::size_t k = std::min<std::size_t>(std::size_t(n), v.size());
  double sum = 0;
  for (std::size_t i = v.size() - k; i < v.size(); ++i) sum += v[i];
  return k > 0 ? sum / double(k) : NAN;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Gathers hyperx-train runs into learning curves and Markdown tables.",
               "hyperx-results"};
  std::string runs_dir = "runs/results", out_dir = "docs/results";
  long long last_n = 3;
  app.add_option("--runs", runs_dir, "folder whose subfolders are hyperx-train runs");
  app.add_option("--out", out_dir, "where the learning-curve pictures go");
  app.add_option("--last", last_n, "table cells average the last N evaluations (default 3)")
      ->check(CLI::PositiveNumber);
  std::vector<std::string> peaks;
  app.add_option("--peak", peaks,
                 "metrics.csv columns whose largest value over all evaluations (and the frames "
                 "where it occurred) get a column of their own, e.g. climbed_first");
  CLI11_PARSE(app, argc, argv);
  try {
    std::vector<Run> runs;
    for (const auto& entry : fs::directory_iterator(runs_dir)) {
      const fs::path cfg = entry.path() / "config.json", csv = entry.path() / "metrics.csv";
      if (!entry.is_directory() || !fs::exists(cfg) || !fs::exists(csv)) continue;
      Run r;
      r.dir = entry.path();
      const hyperx::cli::RunInfo info = hyperx::cli::read_run(entry.path());
      r.env = info.env;
      r.method = info.method;
      r.fields = hyperx::train::describe(info.config);
      r.seed = info.seed;
      r.metrics = read_metrics(csv);
      if (!r.metrics.rows.empty()) runs.push_back(std::move(r));
    }
    hyperx::detail::require(!runs.empty(), "no runs with metrics below '", runs_dir, "'");
    label_variants(runs);
    std::sort(runs.begin(), runs.end(), [](const Run& a, const Run& b) {
      return std::tie(a.env, a.label, a.seed) < std::tie(b.env, b.label, b.seed);
    });
    hyperx::files::create_directories(out_dir);
    std::map<std::string, std::vector<const Run*>> by_env;
    for (const Run& r : runs) by_env[r.env].push_back(&r);

    for (const auto& [env, list] : by_env) {
      // Learning curve: the meta-episode return, mean and min..max over seeds, per method.
      std::map<std::string, std::vector<const Run*>> by_method;
      for (const Run* r : list) by_method[r->label].push_back(r);
      hyperx::viz::LinePlot plot;
      plot.title = env + ": meta-episode return, mean and min-max over seeds";
      plot.x_label = "frames";
      plot.y_label = "evaluation return";
      for (const auto& [method, rs] : by_method) {
        std::size_t n = rs.front()->metrics.rows.size();
        for (const Run* r : rs) n = std::min(n, r->metrics.rows.size());
        std::vector<double> x = rs.front()->metrics.series("frames");
        x.resize(n);
        std::vector<std::vector<double>> ys;
        for (const Run* r : rs) {
          auto y = r->metrics.series("meta_return");
          y.resize(n);
          ys.push_back(y);
        }
        plot.add(hyperx::viz::over_seeds(method + " (" + std::to_string(rs.size()) + " seeds)", x,
                                         ys, hyperx::viz::Band::min_max));
      }
      const fs::path png = fs::path(out_dir) / (env + "_learning_curves.png");
      plot.save(png.string(), 900, 520);

      // The table: one row per run; metrics averaged over its last N evaluations (one evaluation
      // of 16 tasks is noisy), frames and wall time of the last.
      const std::vector<std::string> cols = reported(list.front()->metrics);
      // A --peak column must be there (a typo would silently drop it).
      std::vector<std::string> peak_cols;
      for (const auto& p : peaks) {
        if (list.front()->metrics.column(p) >= 0) {
          peak_cols.push_back(p);
          continue;
        }
        std::string names;
        for (const auto& c : list.front()->metrics.columns)
          names += (names.empty() ? "" : ", ") + c;
        throw hyperx::Error("--peak " + p + ": " + env +
                            "'s metrics.csv has no such column; it has " + names);
      }
      std::cout << "### " << env << "\n\n![learning curves](" << png.filename().string()
                << ")\n\nCurves: every evaluation of each run (the meta-episode return; mean and "
                   "min-max over seeds). Cells: the mean of each run's last "
                << last_n << " evaluations"
                << (peak_cols.empty() ? "" : "; peaks: the best single evaluation")
                << ".\n\n| method | seed | frames | wall time | evaluations |";
      for (const auto& c : cols) std::cout << ' ' << c << " |";
      for (const auto& c : peak_cols) std::cout << " peak " << c << " (at frames) |";
      std::cout << "\n|---|---|---|---|---|";
      for (std::size_t i = 0; i < cols.size() + peak_cols.size(); ++i) std::cout << "---|";
      std::cout << '\n';
      for (const Run* r : list) {
        const auto& m = r->metrics;
        const auto& last = m.rows.back();
        const auto cell = [&](const std::string& name) {
          const int c = m.column(name);
          return c >= 0 && c < int(last.size()) ? last[std::size_t(c)] : NAN;
        };
        const auto recent = [&](const std::string& name) { return recent_mean(m, name, last_n); };
        std::cout << "| " << r->label << " | " << r->seed << " | " << count(cell("frames")) << " | "
                  << fixed(cell("wall_time") / 60, 1) << " min | " << m.rows.size() << " |";
        for (const auto& c : cols) std::cout << ' ' << fixed(recent(c)) << " |";
        // The best single evaluation: a strategy found once and then lost shows here only.
        const std::vector<double> frames = m.series("frames");
        for (const auto& c : peak_cols) {
          const std::vector<double> v = m.series(c);
          std::size_t best = 0;
          for (std::size_t i = 1; i < v.size(); ++i)
            if (v[i] > v[best] || std::isnan(v[best])) best = i;
          std::cout << ' ' << fixed(v[best]) << " (" << count(frames[best]) << ") |";
        }
        std::cout << '\n';
      }
      // Over seeds: the mean and the standard deviation (n - 1) of the runs' cells, per method.
      std::cout << "\n| method | seeds |";
      for (const auto& c : cols) std::cout << ' ' << c << " (mean +- std) |";
      std::cout << "\n|---|---|";
      for (std::size_t i = 0; i < cols.size(); ++i) std::cout << "---|";
      std::cout << '\n';
      for (const auto& [method, rs] : by_method) {
        std::cout << "| " << method << " | " << rs.size() << " |";
        for (const auto& c : cols) {
          std::vector<double> v;
          for (const Run* r : rs) v.push_back(recent_mean(r->metrics, c, last_n));
          double mean = 0, var = 0;
          for (double x : v) mean += x / double(v.size());
          for (double x : v) var += (x - mean) * (x - mean);
          const double sd = v.size() > 1 ? std::sqrt(var / double(v.size() - 1)) : NAN;
          std::cout << ' ' << fixed(mean) << (v.size() > 1 ? " +- " + fixed(sd) : std::string())
                    << " |";
        }
        std::cout << '\n';
      }
      std::cout << '\n';
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hyperx-results: %s\n", e.what());
    return 2;
  }
}

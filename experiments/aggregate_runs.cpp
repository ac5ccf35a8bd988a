#include "experiments/aggregate_runs.h"

#include <algorithm>
#include <map>
#include <nlohmann/json.hpp>
#include <ostream>
#include <set>
#include <sstream>

#include "experiments/config_io.h"
#include "experiments/study.h"
#include "reports/atomic_file.h"
#include "reports/run_directory.h"
#include "skillspace_version.h"

namespace skillspace::experiments {

namespace fs = std::filesystem;

namespace {

bool isSeedDir(const fs::directory_entry& e) {
  return e.is_directory() && e.path().filename().string().rfind("seed-", 0) == 0;
}

// The seed-*/ directories of `dir`, by seed number (a non-numeric suffix sorts after, by name).
std::vector<fs::path> seedDirs(const fs::path& dir) {
  std::vector<std::pair<long long, fs::path>> found;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!isSeedDir(e)) continue;
    const std::string suffix = e.path().filename().string().substr(5);
    const bool numeric = !suffix.empty() && suffix.size() < 10 && suffix.find_first_not_of("0123456789") == std::string::npos;
    found.push_back({numeric ? std::stoll(suffix) : (1LL << 40), e.path()});
  }
  std::sort(found.begin(), found.end());
  std::vector<fs::path> dirs;
  for (auto& [n, p] : found) dirs.push_back(p);
  return dirs;
}

// Every key of a TOML table, dotted, with its value as TOML text.
void flatten(const toml::table& t, const std::string& prefix, std::map<std::string, std::string>& out) {
  for (auto&& [k, v] : t) {
    const std::string key = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    if (const toml::table* sub = v.as_table()) {
      flatten(*sub, key, out);
    } else {
      std::ostringstream s;
      v.visit([&](auto&& n) { s << n; });
      out[key] = s.str();
    }
  }
}

struct RunConfig {
  toml::table table;
  std::unique_ptr<Study> study;             // configured with `table`, its pretrain_dir blanked
  std::map<std::string, std::string> keys;  // of study->resolvedConfig(), without `seeds` and `pretrain_dir`
};

RunConfig readRunConfig(const fs::path& path) {
  if (!fs::exists(path)) throw ConfigError(path.string() + " is missing: every aggregated run needs its config.toml");
  RunConfig c;
  try {
    c.table = parseToml(reports::readFile(path), path.string());
  } catch (const std::runtime_error& e) {
    throw ConfigError(e.what());
  }
  // Compared as this binary resolves it (the study's configure and resolvedConfig): a key added since the run
  // was made counts at its default, so a run written before the key existed aggregates with one written after.
  // pretrain_dir, where a run's pre-trained learners came from (manipulation-transfer, versatility), differs by
  // seed on SLURM (experiments/scripts/manipulation_slurm.sh: one manipulation-pretrain directory each): it is
  // blanked before configuring, so that the aggregate's config names none (each run's config.toml has its own),
  // and left out of the comparison.
  toml::table table = c.table;
  if (table.contains("pretrain_dir")) table.insert_or_assign("pretrain_dir", "");
  toml::table resolved;
  try {
    c.study = makeStudy(table["study"].value_or(std::string()));
    c.study->configure(table);
    resolved = parseToml(c.study->resolvedConfig(), path.string());
  } catch (const std::exception& e) {
    throw ConfigError(path.string() + ": " + e.what());
  }
  flatten(resolved, "", c.keys);
  c.keys.erase("seeds");
  c.keys.erase("pretrain_dir");
  return c;
}

// Refuses two configs that differ in any key but `seeds` (and `pretrain_dir`), naming the first such key.
void requireSameConfig(const RunConfig& a, const fs::path& a_path, const RunConfig& b, const fs::path& b_path) {
  std::set<std::string> keys;
  for (const auto& [k, v] : a.keys) keys.insert(k);
  for (const auto& [k, v] : b.keys) keys.insert(k);
  for (const auto& k : keys) {
    const auto ia = a.keys.find(k), ib = b.keys.find(k);
    const std::string va = ia == a.keys.end() ? "(absent)" : ia->second, vb = ib == b.keys.end() ? "(absent)" : ib->second;
    if (va != vb)
      throw ConfigError(b_path.string() + " differs from " + a_path.string() + " in `" + k + "` (" + vb + " vs " + va +
                        "): only runs of one config apart from their seeds can be aggregated; report the runs apart, or "
                        "move the odd one out");
  }
}

// The run directory's sub-directories that are runs of their own (the didactic suite's studies).
std::vector<std::string> subRuns(const fs::path& run) {
  std::vector<std::string> subs;
  for (const auto& e : fs::directory_iterator(run))
    if (e.is_directory() && fs::exists(e.path() / "manifest.json")) subs.push_back(e.path().filename().string());
  std::sort(subs.begin(), subs.end());
  return subs;
}

// The header line and the rows of a CSV file as text.
std::pair<std::string, std::string> splitHeader(const std::string& text) {
  const auto nl = text.find('\n');
  if (nl == std::string::npos) return {text, ""};
  return {text.substr(0, nl), text.substr(nl + 1)};
}

// Concatenates the CSV files of `runs`/rel into `out`/rel; writes config.toml and manifest.json there.
std::vector<std::string> aggregateDirectory(const fs::path& out, const std::string& rel, const std::vector<fs::path>& runs,
                                            const std::vector<int>& seeds, const nlohmann::ordered_json& provenance) {
  std::vector<std::string> written;
  const fs::path target = rel.empty() ? out : out / rel;
  const fs::path first = rel.empty() ? runs.front() : runs.front() / rel;
  RunConfig config = readRunConfig(first / "config.toml");
  for (const auto& run : runs) {
    const fs::path p = (rel.empty() ? run : run / rel) / "config.toml";
    requireSameConfig(config, first / "config.toml", readRunConfig(p), p);
  }
  fs::create_directories(target);
  std::vector<std::string> csvs;
  for (const auto& e : fs::directory_iterator(first))
    if (e.is_regular_file() && e.path().extension() == ".csv") csvs.push_back(e.path().filename().string());
  std::sort(csvs.begin(), csvs.end());
  const std::string prefix = rel.empty() ? "" : rel + "/";
  for (const auto& f : csvs) {
    std::string header, text;
    for (const auto& run : runs) {
      const fs::path p = (rel.empty() ? run : run / rel) / f;
      if (!fs::exists(p)) throw ConfigError(p.string() + " is missing, but " + (first / f).string() + " exists");
      auto [h, rows] = splitHeader(reports::readFile(p));
      if (header.empty()) header = h;
      else if (h != header)
        throw ConfigError(p.string() + " has the header \"" + h + "\", " + (first / f).string() + " has \"" + header + "\"");
      text += rows;
    }
    reports::writeFileAtomic(target / f, header + "\n" + text);
    written.push_back(prefix + f);
  }

  const std::string study_name = config.table["study"].value_or(std::string());
  Study& study = *config.study;  // configured by readRunConfig
  study.setSeeds(seeds);
  reports::writeFileAtomic(target / "config.toml", "# Aggregate of the runs named in manifest.json (`skillspace report`): "
                                                   "their config with the union of their seeds.\n" +
                                                       study.resolvedConfig());
  reports::RunManifest m;
  m.study = study_name;
  m.skillspace_version = SKILLSPACE_VERSION;
  m.git_revision = SKILLSPACE_GIT_REVISION;
  m.command_line = "skillspace report " + out.string();
  m.seeds = seeds;
  m.cpu_model = reports::readCpuModel();
  m.hostname = reports::readHostname();
  m.start_time = m.end_time = reports::nowIso8601();
  m.status = "success";
  written.push_back(prefix + "config.toml");
  written.push_back(prefix + "manifest.json");
  m.outputs = written;
  auto j = nlohmann::ordered_json::parse(reports::toJson(m));
  for (const auto& [k, v] : provenance.items()) j[k] = v;
  reports::writeFileAtomic(target / "manifest.json", j.dump(2) + "\n");
  return written;
}

}  // namespace

bool holdsSeedRuns(const fs::path& dir) {
  if (!fs::is_directory(dir)) return false;
  for (const auto& e : fs::directory_iterator(dir))
    if (isSeedDir(e)) return true;
  return false;
}

bool holdsSweep(const fs::path& dir) {
  if (!fs::is_directory(dir)) return false;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_directory() && holdsSeedRuns(e.path())) return true;
  return false;
}

std::vector<std::string> aggregateSeeds(const fs::path& dir, std::ostream& log) {
  std::vector<fs::path> runs;
  nlohmann::ordered_json provenance = {{"aggregate_of", nlohmann::json::array()}, {"skipped", nlohmann::json::array()}};
  std::map<int, std::string> seed_owner;
  std::string study_name;
  for (const auto& run : seedDirs(dir)) {
    const std::string name = run.filename().string();
    std::string status = "no manifest.json";
    reports::RunManifest m;
    if (fs::exists(run / "manifest.json")) try {
        m = reports::manifestFromJson(reports::readFile(run / "manifest.json"), (run / "manifest.json").string());
        status = m.status;
      } catch (const std::runtime_error& e) {
        status = std::string("unreadable manifest.json: ") + e.what();
      }
    if (status != "success") {
      log << "skillspace report: skipped " << run.string() << " (status: " << status << ")\n";
      provenance["skipped"].push_back({{"run", name}, {"status", status}});
      continue;
    }
    if (study_name.empty()) study_name = m.study;
    if (m.study != study_name)
      throw ConfigError(run.string() + " is a run of " + m.study + ", " + runs.front().string() +
                        " of " + study_name + "; only runs of one study can be aggregated");
    for (int s : m.seeds)
      if (!seed_owner.emplace(s, name).second)
        throw ConfigError("seed " + std::to_string(s) + " is in both " + (dir / seed_owner[s]).string() + " and " +
                          run.string() + "; each seed may be aggregated once: move one of them out");
    runs.push_back(run);
    provenance["aggregate_of"].push_back(name);
  }
  if (runs.empty())
    throw NothingToAggregate(dir.string() + ": none of its seed-*/ runs finished (manifest status success), so there is nothing "
                      "to aggregate; finish them (experiments/scripts resume them) and report again");
  std::vector<int> seeds;
  for (const auto& [s, owner] : seed_owner) seeds.push_back(s);

  std::vector<std::string> written = aggregateDirectory(dir, "", runs, seeds, provenance);
  for (const auto& sub : subRuns(runs.front()))
    for (const auto& f : aggregateDirectory(dir, sub, runs, seeds, provenance)) written.push_back(f);
  auto study = makeStudy(study_name);
  try {
    for (const auto& f : study->report(dir, log))  // (transfer_aggregate.csv is concatenated, then rewritten)
      if (std::find(written.begin(), written.end(), f) == written.end()) written.push_back(f);
  } catch (const ConfigError&) {
    throw;
  } catch (const std::runtime_error& e) {
    throw ConfigError("cannot report " + dir.string() + ": " + e.what());
  }
  // The manifest lists every file written, the report's too.
  auto manifest = nlohmann::ordered_json::parse(reports::readFile(dir / "manifest.json"));
  manifest["outputs"] = written;
  reports::writeFileAtomic(dir / "manifest.json", manifest.dump(2) + "\n");
  log << "skillspace report: " << dir.string() << ": " << runs.size() << " runs, seeds";
  for (int s : seeds) log << " " << s;
  log << "\n";
  return written;
}

std::vector<std::string> aggregateSweep(const fs::path& dir, std::ostream& log) {
  std::vector<std::string> combinations;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_directory() && holdsSeedRuns(e.path())) combinations.push_back(e.path().filename().string());
  std::sort(combinations.begin(), combinations.end());

  std::vector<std::string> written;
  std::string header, rows, skipped;
  std::set<std::string> studies;
  for (const auto& c : combinations) {
    std::vector<std::string> files;
    try {
      files = aggregateSeeds(dir / c, log);
    } catch (const NothingToAggregate& e) {
      log << "skillspace report: skipped " << (dir / c).string() << ": " << e.what() << "\n";
      skipped += "- `" + c + "`: no finished run\n";
      continue;
    }
    for (const auto& f : files) written.push_back(c + "/" + f);
    const auto manifest = nlohmann::json::parse(reports::readFile(dir / c / "manifest.json"));
    studies.insert(manifest.value("study", ""));
    for (const auto& s : manifest.value("skipped", nlohmann::json::array()))
      skipped += "- `" + c + "/" + s.value("run", "") + "`: status " + s.value("status", "") + "\n";
    // Every table of the summary with the first table's header: one row per claim.
    std::istringstream md(reports::readFile(dir / c / "summary.md"));
    std::string line, table_header;
    bool in_table = false, separator = false;
    while (std::getline(md, line)) {
      if (line.rfind("|", 0) != 0) {
        in_table = false;
        continue;
      }
      if (!in_table) {
        in_table = true;
        separator = true;
        table_header = line;
        if (header.empty()) header = line;
        continue;
      }
      if (separator) {
        separator = false;
        continue;
      }
      if (table_header == header) rows += "| " + c + " " + line + "\n";
    }
  }
  if (header.empty())
    throw ConfigError(dir.string() + ": no combination of the sweep has a finished run; nothing to report");
  if (studies.size() > 1) throw ConfigError(dir.string() + ": its combinations are runs of different studies");
  std::string md = "# Sweep: " + *studies.begin() + "\n\nGenerated by `skillspace report " + dir.string() +
                   "`: one row per combination (its directory name) and claim, from the combination's summary.md, "
                   "which is over all its finished seeds.\n\n";
  std::size_t columns = std::count(header.begin(), header.end(), '|') - std::count(header.begin(), header.end(), '\\');
  md += "| combination " + header + "\n|";
  for (std::size_t i = 0; i < columns; ++i) md += "---|";
  md += "\n" + rows;
  if (!skipped.empty()) md += "\nSkipped (not finished):\n\n" + skipped;
  reports::writeFileAtomic(dir / "sweep.md", md);
  written.push_back("sweep.md");
  return written;
}

}  // namespace skillspace::experiments

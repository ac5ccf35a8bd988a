#include "experiments/cli.h"

#include <CLI/CLI.hpp>
#include <chrono>
#include <filesystem>
#include <iostream>

#include "agent/mlp.h"
#include "dynamics/render.h"
#include "experiments/aggregate_runs.h"
#include "experiments/bench.h"
#include "experiments/config_io.h"
#include "experiments/resources.h"
#include "experiments/unit_runner.h"
#include "experiments/study.h"
#include "reports/atomic_file.h"
#include "reports/run_directory.h"
#include "skillspace_version.h"

namespace skillspace::experiments {

namespace fs = std::filesystem;

std::vector<int> parseSeedList(const std::string& text) {
  std::vector<int> seeds;
  auto bad = [&](const std::string& why) {
    return ConfigError("--seeds \"" + text + "\": " + why + "; expected e.g. 0-4 or 0,3,7");
  };
  auto toInt = [&](const std::string& s) {
    if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos) throw bad("\"" + s + "\" is not a non-negative integer");
    if (s.size() > 7) throw bad("seed " + s + " is too large (at most 9999999)");
    return std::stoi(s);
  };
  std::size_t start = 0;
  while (start <= text.size()) {
    const auto comma = text.find(',', start);
    const std::string part = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const auto dash = part.find('-');
    if (dash == std::string::npos) {
      seeds.push_back(toInt(part));
    } else {
      const int a = toInt(part.substr(0, dash)), b = toInt(part.substr(dash + 1));
      if (b < a) throw bad("range " + part + " is empty");
      if (b - a > 100000) throw bad("range " + part + " is too long");
      for (int s = a; s <= b; ++s) seeds.push_back(s);
    }
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return seeds;
}

namespace {

struct RunArgs {
  std::string target;
  std::string out;
  std::string seeds;
  std::vector<std::string> sets;
  int threads = 1;
  std::string jobs;  // --jobs N as given ("" when not given)
  bool quiet = false;
  bool force = false;
  std::string resume;  // --resume RUN_DIR
  std::string max_memory;  // --max-memory SIZE ("" when not given: kDefaultMaxMemoryBytes)
  bool out_given = false, seeds_given = false, resume_given = false;
};

// A path given on the command line: not empty, at most PATH_MAX (4096) bytes and every component at most
// NAME_MAX (255) bytes, so that it is refused here (exit 2) rather than by the file system mid-run.
void checkPathArgument(const std::string& path, const std::string& what) {
  if (path.empty()) throw ConfigError(what + " \"\": an empty path; name a directory or file, e.g. " + what + " out/run1");
  if (path.size() > 4096)
    throw ConfigError(what + ": the path is " + std::to_string(path.size()) + " bytes long, more than 4096; use a shorter one");
  std::size_t start = 0;
  while (start <= path.size()) {
    const auto slash = path.find('/', start);
    const std::size_t len = (slash == std::string::npos ? path.size() : slash) - start;
    if (len > 255)
      throw ConfigError(what + ": the path component \"" + path.substr(start, 40) + "...\" is " + std::to_string(len) +
                        " bytes long, more than 255 (the file system's limit); use a shorter name");
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
}

// Refuses a run whose estimated memory (Study::estimateMemoryBytes) exceeds --max-memory.
void checkMemory(const Study& study, const std::string& study_name, int jobs, const std::string& max_memory) {
  const std::int64_t limit = max_memory.empty() ? kDefaultMaxMemoryBytes : parseByteSize(max_memory, "--max-memory");
  const std::int64_t need = study.estimateMemoryBytes(jobs);
  if (need > limit)
    throw ConfigError(study_name + ": the run needs an estimated " + formatBytes(need) + " of memory (" +
                      (jobs > 1 ? "with --jobs " + std::to_string(jobs) + ": " : "") +
                      "its learners' networks, replays and batches), more than the limit of " + formatBytes(limit) +
                      "; make the networks (learner.*.hidden), the replay (replay.capacity) or the batch smaller" +
                      (jobs > 1 ? ", lower --jobs" : "") + ", or raise the limit with --max-memory SIZE (e.g. --max-memory " +
                      std::to_string(need / (std::int64_t(1) << 30) + 1) + "G)");
}

// --jobs: "" (not given) is 1; N ≥ 1 runs up to N units at once; 0 one per hardware thread.
int parseJobs(const std::string& text) {
  if (text.empty()) return 1;
  if (text.find_first_not_of("0123456789") != std::string::npos || text.size() > 4 || std::stoi(text) > 1024)
    throw ConfigError("--jobs \"" + text + "\": expected an integer in [0, 1024] (the units run at once; 0: one per "
                      "hardware thread)");
  return resolveJobs(std::stoi(text));
}

// Loads the config table: a study name (its embedded defaults) or a TOML file.
toml::table loadTable(const std::string& target, std::string& study_name) {
  const bool is_file = target.size() > 5 && target.substr(target.size() - 5) == ".toml";
  std::error_code ec;
  if (!is_file && fs::is_directory(target, ec))
    throw ConfigError(target + " is a directory, not a STUDY name or a FILE.toml; pass a study (see `skillspace list`), a "
                      "config file ending in .toml, or --resume " + target + " to continue the run in it");
  if (!is_file && fs::exists(target, ec) && target.find('/') != std::string::npos)
    throw ConfigError(target + ": a config file must end in .toml (and a study is named by `skillspace list`)");
  if (is_file) {
    checkPathArgument(target, "config file");
    if (!fs::exists(target, ec)) throw ConfigError("config file " + target + " does not exist");
    std::string text;
    try {
      text = reports::readFile(target, std::uintmax_t(16) << 20);  // a config is a few kB: 16 MiB at most
    } catch (const std::exception& e) {
      throw ConfigError(std::string(e.what()) + " (a config file, FILE.toml)");
    }
    toml::table t = parseToml(text, target);
    const toml::node* s = t.get("study");
    if (!s)
      throw ConfigError(target + ": the key `study` (a string naming the study, see `skillspace list`) is missing");
    if (!s->is_string())
      throw ConfigError(target + ": study must be a string naming the study (see `skillspace list`), got " +
                        TomlReader::describe(*s));
    study_name = s->as_string()->get();
    return t;
  }
  study_name = target;
  makeStudy(target);  // throws for an unknown name
  return parseToml(defaultConfigText(target), "experiments/configs/" + target + ".toml");
}

std::string joinArgs(int argc, char** argv) {
  std::string s;
  for (int i = 0; i < argc; ++i) s += (i ? " " : "") + std::string(argv[i]);
  return s;
}

// Runs `study` into `dir` under the manifest `m` (experiments/unit_runner.h, runInDirectory).
int executeRun(Study& study, const fs::path& dir, reports::RunManifest& m, const RunArgs& a, bool resume) {
  RunContext ctx;
  ctx.seeds = study.seeds();
  ctx.threads = m.threads;
  ctx.jobs = m.jobs;
  ctx.quiet = a.quiet;
  ctx.resume = resume;
  ctx.log = &std::cerr;
  runInDirectory(study, dir, m, ctx);
  if (!a.quiet) std::cerr << m.study << ": done in " << m.wall_seconds << " s; outputs in " << dir.string() << "\n";
  std::cout << (dir / "summary.md").string() << "\n";
  return 0;
}

// `skillspace run --resume DIR`: the run in DIR continued with its own config.toml and thread count. Every
// check comes before the first write: a refused resume leaves every file as it was.
int doResume(const RunArgs& a, bool threads_given) {
  checkPathArgument(a.resume, "--resume");
  const fs::path dir(a.resume);
  const std::string how = "; pass the --out directory of an earlier `skillspace run`";
  if (!fs::is_directory(dir)) throw ConfigError("--resume " + a.resume + ": no such directory" + how);
  if (!fs::exists(dir / "config.toml"))
    throw ConfigError("--resume " + a.resume + ": no config.toml in it, so it holds no run to resume" + how);
  if (!fs::exists(dir / "manifest.json"))
    throw ConfigError("--resume " + a.resume + ": no manifest.json in it, so it holds no run to resume" + how);
  if (!a.sets.empty() || a.seeds_given)
    throw ConfigError("--resume continues the run with its own config (" + (dir / "config.toml").string() +
                      "); --set and --seeds cannot change it: drop them, or start a new run with another --out");
  if (a.out_given || a.force)
    throw ConfigError("--resume " + a.resume + " writes into that directory; drop --out and --force");
  reports::RunLock lock(dir);  // a second process on the same run is refused, naming the first one's pid
  reports::RunManifest m = readRunManifest(dir);
  if (m.status == "success") {
    std::cerr << "skillspace: " << dir.string() << " is already complete (manifest.json says success); nothing to do\n";
    std::cout << (dir / "summary.md").string() << "\n";
    return 0;
  }
  std::string study_name;
  toml::table table = loadTable((dir / "config.toml").string(), study_name);
  if (!a.target.empty() && a.target != study_name &&
      !(fs::exists(a.target) && fs::equivalent(a.target, dir / "config.toml")))
    throw ConfigError("--resume " + a.resume + " holds a run of " + study_name + ", not " + a.target +
                      "; drop the STUDY argument (the run's own config.toml is used)");
  if (m.study != study_name)
    throw ConfigError("--resume " + a.resume + ": manifest.json names the study " + m.study + " but config.toml " +
                      study_name + "; one of them was edited: restore it, or rerun the study with --force");
  if (threads_given && a.threads != m.threads)
    throw ConfigError("--resume " + a.resume + " was run with --threads " + std::to_string(m.threads) +
                      ", got --threads " + std::to_string(a.threads) + "; drop --threads or pass the same");
  auto study = makeStudy(study_name);
  study->configure(table);
  // The output does not depend on --jobs: a resume may use another one (default: the run's own).
  if (!a.jobs.empty()) m.jobs = parseJobs(a.jobs);
  checkMemory(*study, study_name, m.jobs, a.max_memory);
  // A corrupt, foreign or edited checkpoint, or a units/ that is no directory, is refused before anything
  // is written.
  checkUnitCheckpoints(dir, study->resolvedConfig());
  if (m.git_revision != SKILLSPACE_GIT_REVISION)
    std::cerr << "skillspace: note: " << dir.string() << " was started by git " << m.git_revision
              << ", this is git " << SKILLSPACE_GIT_REVISION << "; a resumed run equals a straight one only for the same build\n";
  if (const std::string here = agent::numericsDescription(); !m.numerics.empty() && m.numerics != here)
    std::cerr << "skillspace: note: " << dir.string() << " was started where the networks' numerics were \""
              << m.numerics << "\", here they are \"" << here
              << "\"; the resumed part rounds differently, so it equals neither run straight through\n";
  m.resumed.push_back(reports::nowIso8601());
  if (!a.quiet) std::cerr << study_name << ": resuming " << dir.string() << " (resume " << m.resumed.size() << ")\n";
  lock.markOwner();
  // Under the lock no other skillspace process writes here: a temporary is what a killed run left behind.
  for (const fs::path& p : removeLeftoverTemporariesOfRun(dir))
    std::cerr << "skillspace: removed " << p.string() << ", a temporary file the interrupted run left\n";
  return executeRun(*study, dir, m, a, true);
}

int doRun(const RunArgs& a, const std::string& command_line, bool threads_given) {
  if (a.resume_given) return doResume(a, threads_given);
  const int jobs = parseJobs(a.jobs);  // bad --jobs is refused before anything is written
  if (a.target.empty())
    throw ConfigError("run: name a STUDY (see `skillspace list`) or a FILE.toml, or pass --resume RUN_DIR to continue a run");
  if (a.out_given) checkPathArgument(a.out, "--out");
  if (a.seeds_given && a.seeds.empty())
    throw ConfigError("--seeds \"\": no seeds given; expected e.g. 0-4 or 0,3,7 (drop --seeds to use the config's `seeds`)");
  std::string study_name;
  toml::table table = loadTable(a.target, study_name);
  for (const auto& s : a.sets) applyOverride(table, s);
  if (a.seeds_given) {  // already in the first configure: a study may check its inputs per seed (pretrain_dir)
    toml::array seeds;
    for (int s : parseSeedList(a.seeds)) seeds.push_back(s);
    table.insert_or_assign("seeds", seeds);
  }
  auto study = makeStudy(study_name);
  study->configure(table);
  if (a.seeds_given) {
    study->setSeeds(parseSeedList(a.seeds));
    study->configure(parseToml(study->resolvedConfig(), "the config with --seeds " + a.seeds));  // validated again
  }
  if (study->seeds().empty()) throw ConfigError("seeds: at least one seed is needed, got []");
  // The whole resolved config is valid (ranges, the rules across sections); now what it needs must fit.
  checkMemory(*study, study_name, jobs, a.max_memory);

  const fs::path dir = a.out_given ? fs::path(a.out) : fs::path("out") / study_name;
  reports::prepareRunDirectory(dir, a.force);
  reports::RunLock lock(dir);  // another process running in `dir` (with --force) is refused, naming its pid
  reports::prepareRunDirectory(dir, a.force);  // again, under the lock: a run that started meanwhile is kept
  lock.markOwner();
  // (the path in a comment line: a newline in it is written as \n, so the comment stays one line)
  std::string shown = (dir / "config.toml").string();
  for (std::size_t i = 0; (i = shown.find('\n', i)) != std::string::npos; i += 2) shown.replace(i, 1, "\\n");
  reports::writeFileAtomic(dir / "config.toml",
                           "# Resolved config of this run: `skillspace run " + shown + "` repeats it.\n" +
                               study->resolvedConfig());

  reports::RunManifest m;
  m.study = study_name;
  m.skillspace_version = SKILLSPACE_VERSION;
  m.git_revision = SKILLSPACE_GIT_REVISION;
  m.command_line = command_line;
  m.seeds = study->seeds();
  m.threads = a.threads;
  m.jobs = jobs;
  m.cpu_model = reports::readCpuModel();
  m.numerics = agent::numericsDescription();
  m.hostname = reports::readHostname();
  m.start_time = reports::nowIso8601();
  return executeRun(*study, dir, m, a, false);
}

// `skillspace report DIR`: one run directory, or the OUT of run_seeds.sh (seed-*/ runs, aggregated into DIR)
// or of sweep.sh (combinations, each aggregated, and DIR/sweep.md); experiments/aggregate_runs.h.
int doReport(const std::string& dir) {
  checkPathArgument(dir, "report");
  const fs::path d(dir);
  if (!fs::is_directory(d))
    throw ConfigError(dir + " is not a run directory (" + (fs::exists(d) ? "not a directory" : "it does not exist") + ")" +
                      "; pass the --out of a `skillspace run`, or the OUT of experiments/scripts/run_seeds.sh or sweep.sh");
  reports::RunLock lock(d);  // not while a run (or another report) writes into it
  if (holdsSeedRuns(d) || holdsSweep(d)) {
    const auto written = holdsSeedRuns(d) ? aggregateSeeds(d, std::cerr) : aggregateSweep(d, std::cerr);
    for (const auto& f : written) std::cout << (d / f).string() << "\n";
    return 0;
  }
  if (!fs::exists(d / "manifest.json"))
    throw ConfigError(dir + " is not a run directory (no manifest.json) and holds no seed-*/ runs or sweep combinations; "
                      "pass the --out of a `skillspace run`, or the OUT of experiments/scripts/run_seeds.sh or sweep.sh");
  reports::RunManifest m;
  try {
    m = reports::manifestFromJson(reports::readFile(d / "manifest.json"), (d / "manifest.json").string());
  } catch (const std::runtime_error& e) {
    throw ConfigError(e.what());
  }
  auto study = makeStudy(m.study);
  std::vector<std::string> written;
  try {
    written = study->report(d, std::cerr);
  } catch (const std::runtime_error& e) {
    throw ConfigError(std::string("cannot report ") + dir + ": " + e.what());
  }
  for (const auto& f : written) std::cout << (d / f).string() << "\n";
  return 0;
}

}  // namespace

int runCli(int argc, char** argv) {
  CLI::App app{"skillspace: learn robot skill embeddings in Simbody physics (Hausman et al., ICLR 2018)"};
  app.set_version_flag("--version", std::string("skillspace ") + SKILLSPACE_VERSION + " (git " + SKILLSPACE_GIT_REVISION + ")");
  app.require_subcommand(1);

  RunArgs run_args;
  auto* run = app.add_subcommand("run", "Run a study (a name from `skillspace list`, or a TOML config file)");
  run->add_option("study", run_args.target, "STUDY name or FILE.toml (not needed with --resume)");
  run->add_option("--out", run_args.out, "Run directory (default out/<study>)");
  run->add_option("--seeds", run_args.seeds, "Seeds, e.g. 0-4 or 0,3,7 (default: the config's `seeds`)");
  run->add_option("--set", run_args.sets, "Override a config value: --set key.sub=value (repeatable; TOML value)");
  run->add_option("--threads", run_args.threads, "Actor threads of the learning studies (1: the deterministic mode, bit-identical per seed; N > 1: threaded, not bit-identical)")->check(CLI::Range(1, 256));
  run->add_option("--jobs", run_args.jobs,
                  "Units (seed x variant runs) run at once in worker threads (default 1; 0: one per hardware thread); "
                  "the output does not depend on it; with --threads T a run uses up to jobs x T actor threads")
      ->type_name("N");
  run->add_flag("--quiet", run_args.quiet, "No progress output");
  run->add_flag("--force", run_args.force, "Overwrite a run directory that holds an earlier run");
  run->add_option("--resume", run_args.resume,
                  "Continue the interrupted or failed run in RUN_DIR from its checkpoints, with its own config.toml "
                  "(no --set, --seeds, --out, --force); a complete run is left as it is");
  run->add_option("--max-memory", run_args.max_memory,
                  "Refuse a run whose estimated memory (networks, replays, batches of the units run at once) exceeds "
                  "SIZE, e.g. 512M, 8G (default 4G)")
      ->type_name("SIZE");
  run->footer(
      "A config file must end in .toml (its `study` key names the study); a STUDY name runs that study's defaults "
      "(experiments/configs/<study>.toml).\n"
      "Exit codes: 0 success (or --resume of a complete run); 1 the run failed (manifest.json says failed: ...); "
      "2 bad input (a config value, key or type, a missing or corrupt file, a bad argument, a run directory in use "
      "by another process): refused with a message before anything is written.");

  auto* list = app.add_subcommand("list", "List the studies, one line each");

  std::string report_dir;
  auto* report = app.add_subcommand("report", "Regenerate summary.md and figures from a run directory's CSV files; "
                                    "or aggregate the seed-*/ runs of a run_seeds.sh OUT, or every combination of a sweep (sweep.md)");
  report->add_option("run_dir", report_dir, "A run directory (the --out of `skillspace run`), or the OUT of run_seeds.sh/sweep.sh")->required();

  std::string bench_name;
  BenchOptions bench_options;
  auto* bench = app.add_subcommand("bench", "Benchmarks: " + [] {
    std::string s;
    for (const auto& n : benchNames()) s += (s.empty() ? "" : ", ") + n;
    return s;
  }() + " (default: all)");
  bench->add_option("name", bench_name, "Benchmark name");
  bench->add_flag("--csv", bench_options.csv, "CSV output");
  bench->add_option("--repeats", bench_options.repeats, "Repeated measurements (median reported)")->check(CLI::Range(1, 1000));

  std::string render_scene, render_out;
  auto* render = app.add_subcommand("render", "Draw a manipulation scene (top and side views) to a PNG, headless (gnuplot)");
  render->add_option("scene", render_scene, "Scene name (e.g. push-to-goal; an unknown name lists them)")->required();
  render->add_option("--out", render_out, "Output PNG file")->required();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }

  try {
    if (*run) {
      run_args.out_given = run->count("--out") > 0;
      run_args.seeds_given = run->count("--seeds") > 0;
      run_args.resume_given = run->count("--resume") > 0;
      return doRun(run_args, joinArgs(argc, argv), run->count("--threads") > 0);
    }
    if (*list) {
      for (const auto& s : studyRegistry()) std::cout << s.name << "\t" << s.description << "\n";
      return 0;
    }
    if (*report) return doReport(report_dir);
    if (*render) {
      checkPathArgument(render_out, "--out");
      try {
        dynamics::renderScene(render_scene, render_out);
      } catch (const dynamics::RenderError& e) {
        throw ConfigError(e.what());
      }
      std::cout << render_out << "\n";
      return 0;
    }
    if (*bench) {
      if (bench_name.empty())
        for (const auto& n : benchNames()) runBench(n, bench_options, std::cout);
      else runBench(bench_name, bench_options, std::cout);
      return 0;
    }
  } catch (const ConfigError& e) {
    std::cerr << "skillspace: error: " << e.what() << "\n";
    return 2;
  } catch (const reports::RunDirectoryError& e) {
    std::cerr << "skillspace: error: " << e.what() << "\n";
    return 2;
  } catch (const reports::UnreadableFileError& e) {
    std::cerr << "skillspace: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "skillspace: failed: " << e.what() << "\n";
    return 1;
  }
  return 1;
}

}  // namespace skillspace::experiments

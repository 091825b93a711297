// paonav-validate: the paper's plastic-bone study (3 pelvises x 2 hips x 20
// random reorientations, compared with a reference tracker), replicated in
// simulation through the same host core as paonavd.

#include <CLI/CLI.hpp>

#include <atomic>
#include <cstdio>
#include <iostream>
#include <mutex>
#include <thread>

#include <unistd.h>

#include "paonav/common/atomic_file.h"
#include "paonav/common/log.h"
#include "paonav/validate/budget.h"
#include "paonav/validate/report.h"
#include "paonav/validate/runner.h"
#include "paonav/validate/study.h"

using namespace paonav;
using namespace paonav::validate;

namespace {

class ProgressBoard {
 public:
  ProgressBoard(std::vector<std::string> names, bool enabled) : names_(std::move(names)), done_(names_.size(), 0.0), enabled_(enabled) {}
  void set(size_t i, double f) {
    std::lock_guard lock(m_);
    const bool finished = f >= 1.0 && done_[i] < 1.0;
    done_[i] = f;
    if (!enabled_) return;
    if (!tty_) {  // a log file gets one line per finished case, not a redrawn bar
      if (finished) std::fprintf(stderr, "case %s done\n", names_[i].c_str());
      return;
    }
    double total = 0;
    for (double d : done_) total += d;
    total /= static_cast<double>(done_.size());
    const int width = 30;
    const int filled = static_cast<int>(total * width);
    std::fprintf(stderr, "\r[%.*s%*s] %5.1f %%  %s %3.0f %%   ", filled, "##############################",
                 width - filled, "", total * 100, names_[i].c_str(), f * 100);
    std::fflush(stderr);
  }
  void finish() {
    if (enabled_ && tty_) std::fprintf(stderr, "\n");
  }

 private:
  std::vector<std::string> names_;
  std::vector<double> done_;
  bool enabled_;
  bool tty_ = ::isatty(STDERR_FILENO) != 0;
  std::mutex m_;
};

// Runs every case of the study (jobs in parallel) and summarises it.
struct StudyRun {
  std::vector<CaseResult> cases;
  std::vector<ModeSummary> modes;
};
Result<StudyRun> runStudy(const Study& study, const RunOptions& ro, unsigned jobs, bool quiet) {
  const size_t n = study.cases.size();
  std::vector<std::string> names;
  for (const auto& c : study.cases) names.push_back(c.name);
  if (!quiet) {
    std::fprintf(stderr, "study %s: %zu cases x %d reorientations at %.0f frames/s, modes:", study.name.c_str(), n,
                 study.reorientations, ro.fps);
    for (const auto& m : study.modes) std::fprintf(stderr, " %s", m.c_str());
    std::fprintf(stderr, "\n");
  }
  ProgressBoard board(names, !quiet);
  std::vector<std::optional<Result<CaseResult>>> results(n);
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  for (unsigned w = 0; w < std::min<size_t>(jobs, n); ++w)
    pool.emplace_back([&] {
      for (size_t i; (i = next.fetch_add(1)) < n;) {
        RunOptions o = ro;
        o.progress = [&board, i](double f) { board.set(i, f); };
        results[i] = runCase(study, i, o);
      }
    });
  for (auto& t : pool) t.join();
  board.finish();
  StudyRun run;
  for (size_t i = 0; i < n; ++i) {
    if (!results[i]->ok()) return results[i]->error().wrap("case " + names[i]);
    run.cases.push_back(results[i]->value());
  }
  PAONAV_ASSIGN_OR_RETURN(run.modes, summarise(study, run.cases));
  return run;
}

// --budget / --what-if: every variant run in turn, one table, one figure.
int runVariants(const std::vector<Variant>& variants, const std::string& kind, const RunOptions& ro, unsigned jobs,
                bool quiet, const std::filesystem::path& out) {
  std::vector<VariantResult> rows;
  for (const Variant& v : variants) {
    if (!quiet) std::fprintf(stderr, "%s variant %s: %s\n", kind.c_str(), v.name.c_str(), v.what.c_str());
    RunOptions o = ro;
    if (v.fps > 0) o.fps = v.fps;
    auto run = runStudy(v.study, o, jobs, quiet);
    if (!run) {
      std::cerr << "paonav-validate: " << kind << " variant " << v.name << ": " << run.error().message << "\n";
      return 1;
    }
    rows.push_back({v, run->modes});
  }
  const std::string title = kind + ": " + (variants.empty() ? std::string() : variants.back().study.name);
  Status st = writeVariantsCsv(rows, out / (kind + ".csv"));
  if (st) st = writeFileAtomic(out / (kind + ".json"), variantsJson(rows).dump(2) + "\n");
  if (st) st = writeBoxPlot(variantsPlot(title, rows), out / (kind + ".png"), out / (kind + ".svg"));
  if (!st) {
    std::cerr << "paonav-validate: " << st.error().message << "\n";
    return 1;
  }
  std::printf("%s", variantsTable(rows).c_str());
  std::printf("wrote %s/{%s.csv,%s.json,%s.png,%s.svg}\n", out.c_str(), kind.c_str(), kind.c_str(), kind.c_str(),
              kind.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Replicate the paper's validation study in simulation: every case runs the whole\n"
      "workflow (calibration, APP registration, t0, random reorientations) through the\n"
      "host core on rendered camera frames and simulated BNO055 samples, once per fusion\n"
      "mode, and compares the angles with a reference tracker.\n\n"
      "Writes to --out: measurements.csv (one row per reorientation and mode),\n"
      "summary.json (per mode under modes.<name>), fig5.png and fig5.svg (the paper's\n"
      "Fig. 5 box plot), and prints a table.\n\n"
      "Examples:\n"
      "  paonav-validate                          # the default paper study\n"
      "  paonav-validate --study tools/validate/studies/occlusion.toml --out occl\n"
      "  paonav-validate --print-default-study > my-study.toml\n\n"
      "Error budget: --budget runs the study with every error source off (\"none\"),\n"
      "each source alone at the study's magnitude, and all together (\"all\"), and\n"
      "writes budget.csv, budget.json and budget.png/svg (one box per mode and\n"
      "variant). --what-if runs design changes on the study: an IMU on the tracking\n"
      "unit (modes NAME:pelvis-imu), a 50 mm marker, 120 frames/s (what-if.*).\n"
      "Modes are NAME[:OPTION,...] with NAME mekf, paper, marker-only or imu-only\n"
      "and options frame (read at frame instants, as the paper reads its filter),\n"
      "q=X (paper process noise /s), r=X (marker noise, degrees), pelvis-imu.\n"
      "  paonav-validate --study tools/validate/studies/realistic.toml --budget --out budget\n"
      "  paonav-validate --study tools/validate/studies/realistic.toml --cases 2 --what-if\n"
      "  paonav-validate --study tools/validate/studies/paper-setup.toml --sweep-paper",
      "paonav-validate"};
  app.set_version_flag("--version", std::string("paonav-validate ") + PAONAV_VERSION);
  std::string studyPath, outDir = "validation-out", size = "1280x720";
  double fps = 30.0;
  unsigned jobs = std::max(1u, std::thread::hardware_concurrency());
  bool quiet = false, printDefault = false, budget = false, whatIf = false, sweepPaper = false;
  int caseLimit = 0, reorientations = 0;
  std::vector<std::string> modesOverride;
  app.add_option("--study", studyPath, "study TOML file (default: the built-in paper study)");
  app.add_option("--out", outDir, "output directory")->capture_default_str();
  app.add_option("--size", size, "rendered frame size WIDTHxHEIGHT")->capture_default_str();
  app.add_option("--fps", fps, "camera frame rate")->check(CLI::Range(1.0, 120.0))->capture_default_str();
  app.add_option("--jobs", jobs, "cases run in parallel")->check(CLI::Range(1u, 64u))->capture_default_str();
  app.add_flag("--quiet", quiet, "no progress output");
  app.add_flag("--print-default-study", printDefault, "print the built-in study file and exit");
  auto* budgetFlag = app.add_flag("--budget", budget, "error budget: none, each source alone, all (budget.*)");
  app.add_flag("--what-if", whatIf, "design what-ifs: pelvis IMU, larger marker, 120 fps (what-if.*)")->excludes(budgetFlag);
  app.add_flag("--sweep-paper", sweepPaper,
               "run the paper filter read at frame instants over a grid of Q and R (modes replaced) and "
               "report the best setting")
      ->excludes(budgetFlag);
  app.add_option("--cases", caseLimit, "run only the first N cases (0: all)")->check(CLI::Range(0, 1000));
  app.add_option("--modes", modesOverride, "modes instead of the study's, e.g. --modes mekf,paper:frame")
      ->delimiter(',');
  app.add_option("--reorientations", reorientations, "reorientations per case instead of the study's (0: the study's)")
      ->check(CLI::Range(0, 1000));
  CLI11_PARSE(app, argc, argv);
  log::setProgramName("paonav-validate");
  // The simulated devices' progress (the BNO055 driver's calibration hints)
  // is not a study's output; warnings and errors still show.
  log::setLevel(log::Level::kWarn);

  if (printDefault) {
    std::cout << defaultStudyToml();
    return 0;
  }
  auto study = loadStudy(studyPath);
  if (!study) {
    std::cerr << "paonav-validate: " << study.error().message << "\n";
    return 2;
  }
  if (reorientations > 0) study->reorientations = reorientations;
  if (!modesOverride.empty()) {
    for (const std::string& m : modesOverride)
      if (auto spec = parseModeSpec(m); !spec) {
        std::cerr << "paonav-validate: --modes: " << spec.error().message << "\n";
        return 2;
      }
    study->modes = modesOverride;
  }
  if (caseLimit > 0 && static_cast<size_t>(caseLimit) < study->cases.size()) study->cases.resize(static_cast<size_t>(caseLimit));
  RunOptions ro;
  if (std::sscanf(size.c_str(), "%dx%d", &ro.width, &ro.height) != 2 || ro.width < 64 || ro.height < 64) {
    std::cerr << "paonav-validate: --size \"" << size << "\" is not WIDTHxHEIGHT\n";
    return 2;
  }
  ro.fps = fps;
  const std::filesystem::path out(outDir);
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) {
    std::cerr << "paonav-validate: cannot create " << out << ": " << ec.message() << "\n";
    return 1;
  }
  if (sweepPaper) {
    // Q (process noise per second per component) and R (marker sigma) over
    // three decades each; mekf alongside for comparison.
    study->modes = {"mekf"};
    for (const char* q : {"1e-6", "1e-3", "1"})
      for (const char* r : {"0.25", "1", "4"})
        study->modes.push_back(std::string("paper:frame,q=") + q + ",r=" + r);
  }
  if (budget) return runVariants(budgetVariants(*study), "budget", ro, jobs, quiet, out);
  if (whatIf) return runVariants(whatIfVariants(*study), "what-if", ro, jobs, quiet, out);

  auto run = runStudy(*study, ro, jobs, quiet);
  if (!run) {
    std::cerr << "paonav-validate: " << run.error().message << "\n";
    return 1;
  }
  const std::vector<CaseResult>& cases = run->cases;
  const std::vector<ModeSummary>& modes = run->modes;
  Status st = writeMeasurementsCsv(cases, out / "measurements.csv");
  if (st) st = writeFileAtomic(out / "summary.json", summaryJson(*study, cases, modes).dump(2) + "\n");
  if (st) st = writeBoxPlot(boxPlotData(*study, modes), out / "fig5.png", out / "fig5.svg");
  if (!st) {
    std::cerr << "paonav-validate: " << st.error().message << "\n";
    return 1;
  }
  std::printf("%s", summaryTable(modes).c_str());
  if (sweepPaper) {
    // Best by the mean of the two MADs.
    const ModeSummary* best = nullptr;
    for (const ModeSummary& m : modes)
      if (m.mode.rfind("paper", 0) == 0 &&
          (!best || m.inclination.meanAbs + m.anteversion.meanAbs < best->inclination.meanAbs + best->anteversion.meanAbs))
        best = &m;
    if (best)
      std::printf("best paper setting: %s (MAD %.3f inc / %.3f ant)\n", best->mode.c_str(), best->inclination.meanAbs,
                  best->anteversion.meanAbs);
  }
  for (const CaseResult& c : cases)
    std::printf("  %-6s calibration %.3f deg off (%d pairs, residual %.3f deg), registration %.3f deg off, %.0f frames/s\n",
                c.caseName.c_str(), c.calibrationErrorDeg, c.calibrationPairs, c.calibrationResidualDeg,
                c.registrationErrorDeg, c.framesPerSecond);
  std::printf("wrote %s/{measurements.csv,summary.json,fig5.png,fig5.svg}\n", out.c_str());
  return 0;
}

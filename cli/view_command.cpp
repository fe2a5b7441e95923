// `scenic view`: the browser viewer of an experiment's results folder, served read-only on
// 127.0.0.1 (server/http_server.h), or one picture of it written by a headless Chromium.

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <fstream>
#include <iostream>
#include <mutex>
#include <optional>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/args.h"
#include "cli/commands.h"
#include "cli/process.h"
#include "geometry/file_io.h"
#include "server/http_server.h"

namespace scenic::cli {
namespace {

struct ViewArgs {
  std::filesystem::path results;
  int port = 7879;
  bool open = false;
  std::filesystem::path screenshot;  // non-empty: write one picture and exit
  std::string planner;               // empty: the results' first planner
  int pair = -1;                     // -1: the last pair
  int width = 1280, height = 800;
  double timeout = 120;              // seconds the picture may take
  std::string browser;               // empty: chromium on PATH (or $SCENIC_BROWSER)
  std::string layers;                // empty: the page's defaults
  std::optional<double> cut;         // hide everything above this height (m)
};

const char* kUsage =
    "usage: scenic view RESULTS_DIR [--port N] [--open]\n"
    "       scenic view RESULTS_DIR --screenshot OUT.png [--planner P] [--pair K] [--size WxH]\n"
    "Serves the viewer of an experiment's results on 127.0.0.1 until interrupted (Ctrl-C): the\n"
    "reconstruction by error, the ground truth, the map's voxels, the trajectories with a pair\n"
    "slider, the particles and goals, the curves of metrics.csv, one planner at a time.\n";

// "WxH", each in [64, 8192].
std::function<void(const std::string&)> SetSize(int* width, int* height) {
  return [width, height](const std::string& v) {
    const std::size_t x = v.find('x');
    if (x == std::string::npos) throw std::invalid_argument("must be WxH, e.g. 1280x800, got '" + v + "'");
    SetInteger(width, OptionRange::Closed(64, 8192))(v.substr(0, x));
    SetInteger(height, OptionRange::Closed(64, 8192))(v.substr(x + 1));
  };
}

std::vector<Option> ViewOptions(ViewArgs* a) {
  return {
      {"port", "N", "the page's port (0 picks a free port)", SetInteger(&a->port, OptionRange::Closed(0, 65535)), Show(&a->port)},
      {"open", "", "open the page in the desktop's browser (xdg-open)", SetSwitch(&a->open)},
      {"screenshot", "OUT", "write the page's 3D view as a PNG with a headless Chromium, then exit", SetPath(&a->screenshot)},
      {"planner", "P", "the planner shown (default: scenic, else the first the results hold)", SetText(&a->planner)},
      {"pair", "K", "the state after pair K (default: the last)", SetInteger(&a->pair, OptionRange::AtLeast(0))},
      {"size", "WxH", "the picture's size in pixels, each side in [64, 8192]", SetSize(&a->width, &a->height),
       [a] { return std::to_string(a->width) + "x" + std::to_string(a->height); }},
      {"layers", "LIST", "the layers shown, comma-separated, of truth, reconstruction, pairs (the points of pairs <= K), "
       "occupied, frontier, trajectories, cameras, current, goals, particles (default: truth,pairs,trajectories,cameras,"
       "current,goals,particles)", SetText(&a->layers)},
      {"cut", "Z", "hide everything above height Z (m): a closed room's ceiling hides the rest",
       [a](const std::string& v) {
         double z = 0;
         SetNumber(&z, OptionRange::Finite())(v);
         a->cut = z;
       }},
      {"timeout", "S", "seconds the picture may take", SetNumber(&a->timeout, OptionRange::Above(0)), Show(&a->timeout)},
      {"browser", "PATH", "the Chromium to use (default: $SCENIC_BROWSER, else chromium-headless-shell or chromium on PATH)",
       SetText(&a->browser)},
  };
}

// The arguments; std::nullopt when --help was given (and printed).
std::optional<ViewArgs> ParseViewArgs(const std::vector<std::string>& args) {
  ViewArgs a;
  std::vector<Option> table = ViewOptions(&a);
  std::vector<std::string> folders;
  if (!ParseArguments(table, "view", args, &folders)) {
    std::cout << kUsage;
    PrintOptions(std::cout, table);
    return std::nullopt;
  }
  if (folders.size() > 1) throw std::invalid_argument("one results folder only (also given: " + folders[1] + ")");
  if (!folders.empty()) a.results = folders.front();
  if (a.results.empty()) throw std::invalid_argument("give the results folder (scenic view RESULTS_DIR)");
  if (!std::filesystem::is_regular_file(a.results / "summary.json")) {
    const bool seeds = std::filesystem::is_regular_file(a.results / "seed1" / "summary.json");
    throw std::invalid_argument(a.results.string() + " is not an experiment's results folder (no summary.json)" +
                                (seeds ? ": it holds --seeds runs, view one of them, e.g. " + (a.results / "seed1").string() : ""));
  }
  if (!a.layers.empty() && !std::regex_match(a.layers, std::regex("[a-z]+(,[a-z]+)*")))
    throw std::invalid_argument("--layers: layer names, comma-separated (truth, reconstruction, pairs, occupied, frontier, "
                                "trajectories, cameras, current, goals, particles)");
  if (a.screenshot.empty() && (!a.planner.empty() || a.pair != -1 || !a.layers.empty() || a.cut))
    throw std::invalid_argument(
        "--planner, --pair, --layers and --cut choose a --screenshot's view (the page has a control for each)");
  return a;
}

// The files of a results folder the page reads: the experiment's tables and PLY files, top level
// only, nothing else.
server::FileRoute ResultsRoute(const std::filesystem::path& dir) {
  return {"/results/", dir,
          std::regex("summary\\.json|metrics\\.csv|pairs\\.csv|iterations\\.csv|ground_truth\\.ply|"
                     "[A-Za-z0-9_.-]+_(reconstruction|trajectories|voxels|pairs|particles_iter[0-9]+)\\.ply")};
}

// The planners a results folder holds (summary.json's order), and a check of the one asked for.
std::vector<std::string> Planners(const std::filesystem::path& results) {
  std::ifstream in(results / "summary.json");
  nlohmann::json summary;
  try {
    summary = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument((results / "summary.json").string() + " is not valid JSON: " + e.what());
  }
  std::vector<std::string> planners;
  if (summary.contains("planners") && summary["planners"].is_object())
    for (const auto& [label, run] : summary["planners"].items()) planners.push_back(label);
  if (planners.empty()) throw std::invalid_argument((results / "summary.json").string() + " lists no planner's run");
  return planners;
}

std::string FindBrowser(const std::string& given) {
  if (!given.empty()) return given;
  if (const char* env = std::getenv("SCENIC_BROWSER"); env && *env) return env;
  for (const char* name : {"chromium-headless-shell", "chromium", "chromium-browser", "google-chrome"})
    if (const auto path = FindOnPath(name)) return path->string();
  throw std::runtime_error(
      "--screenshot needs Chromium: none on PATH (apt-get install chromium-headless-shell, or --browser PATH)");
}

std::string Tail(const std::filesystem::path& log, std::size_t lines) {
  std::ifstream in(log);
  std::vector<std::string> all;
  for (std::string line; std::getline(in, line);) all.push_back(line);
  std::string tail;
  for (std::size_t i = all.size() > lines ? all.size() - lines : 0; i < all.size(); ++i) tail += "  " + all[i] + "\n";
  return tail;
}

// What the page posts back in capture mode: the PNG, or the reason it could not draw one.
struct Capture {
  std::mutex mutex;
  std::condition_variable done;
  std::optional<std::string> error;  // set with finished
  bool finished = false;
};

int Screenshot(const ViewArgs& a, server::HttpOptions options) {
  const std::vector<std::string> planners = Planners(a.results);
  const bool has_scenic = std::find(planners.begin(), planners.end(), "scenic") != planners.end();
  const std::string planner = !a.planner.empty() ? a.planner : has_scenic ? "scenic" : planners.front();
  if (std::find(planners.begin(), planners.end(), planner) == planners.end()) {
    std::string known;
    for (const std::string& p : planners) known += (known.empty() ? "" : ", ") + p;
    throw std::invalid_argument("--planner " + planner + ": the results hold " + known);
  }
  const std::string browser = FindBrowser(a.browser);
  auto capture = std::make_shared<Capture>();
  const std::filesystem::path out = a.screenshot;
  options.port = 0;
  options.post_target = "/api/screenshot";
  options.post = [capture, out](const std::string& body) -> std::pair<int, std::string> {
    std::lock_guard lock(capture->mutex);
    if (capture->finished) return {409, "already done\n"};
    if (body.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0) {
      WriteFileAtomically(out, body);
    } else {
      capture->error = body.empty() ? "the page sent nothing" : body;
    }
    capture->finished = true;
    capture->done.notify_all();
    return {200, "ok\n"};
  };
  server::HttpServer http(std::move(options));
  const int port = http.Listen();
  std::thread serving([&http] { http.Run(); });
  const std::filesystem::path profile = std::filesystem::temp_directory_path() / ("scenic-view-" + std::to_string(getpid()));
  std::filesystem::create_directories(profile);
  const std::string url = "http://127.0.0.1:" + std::to_string(port) + "/?capture=1&planner=" + planner +
                          "&size=" + std::to_string(a.width) + "x" + std::to_string(a.height) +
                          (a.pair >= 0 ? "&pair=" + std::to_string(a.pair) : "") + (a.layers.empty() ? "" : "&layers=" + a.layers) +
                          (a.cut ? "&cut=" + std::to_string(*a.cut) : "");
  std::optional<std::string> failure;
  {
    ChildProcess chromium({browser, "--headless=new", "--no-sandbox", "--no-first-run", "--disable-extensions",
                    "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--hide-scrollbars",
                    "--window-size=" + std::to_string(a.width) + "," + std::to_string(a.height),
                    "--user-data-dir=" + (profile / "profile").string(), url},
                   profile / "browser.log");
    std::cerr << "[view] drawing " << planner << (a.pair >= 0 ? " after pair " + std::to_string(a.pair) : "") << " with "
              << browser << "\n";
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(a.timeout);
    std::unique_lock lock(capture->mutex);
    while (!capture->finished) {
      if (capture->done.wait_for(lock, std::chrono::milliseconds(200)) == std::cv_status::timeout) {
        if (chromium.Exited()) {
          failure = "the browser exited before the page was drawn:\n" + Tail(profile / "browser.log", 8);
          break;
        }
        if (std::chrono::steady_clock::now() > deadline) {
          failure = "the page was not drawn within " + std::to_string(a.timeout) + " s:\n" + Tail(profile / "browser.log", 8);
          break;
        }
      }
    }
    if (!failure && capture->error) failure = "the page could not draw it: " + *capture->error;
  }
  http.Stop();
  serving.join();
  std::error_code ignored;
  std::filesystem::remove_all(profile, ignored);
  if (failure) throw std::runtime_error(*failure);
  std::cout << "scenic view: wrote " << out.string() << std::endl;
  return 0;
}

}  // namespace

int RunView(const std::vector<std::string>& args) {
  const std::optional<ViewArgs> parsed = ParseViewArgs(args);
  if (!parsed) return 0;
  const ViewArgs& a = *parsed;
  const std::filesystem::path viewer = Installed("viewer");
  if (!std::filesystem::is_regular_file(viewer / "vendor" / "three.module.js"))
    throw std::runtime_error("the viewer's three.js is missing (" + (viewer / "vendor").string() +
                             "): run scripts/setup, then build again");
  const server::FileRoute results = ResultsRoute(a.results);
  server::HttpOptions options;
  options.bind = "127.0.0.1";  // read-only files: never beyond this machine
  options.port = a.port;
  options.routes = {server::ViewerRoute(viewer), results};
  const std::string folder = std::filesystem::absolute(a.results).lexically_normal().filename().string();
  options.manifest = [results, folder] {
    return nlohmann::json{{"mode", "results"}, {"folder", folder}, {"files", server::ListRoute(results)}};
  };
  if (!a.screenshot.empty()) return Screenshot(a, std::move(options));
  server::HttpServer http(std::move(options));
  const int port = http.Listen();
  const std::string url = "http://127.0.0.1:" + std::to_string(port) + "/";
  std::cout << "scenic view: " << a.results.string() << " at " << url << " (Ctrl-C stops)" << std::endl;
  if (a.open && std::system(("xdg-open '" + url + "' >/dev/null 2>&1 &").c_str()) != 0)
    std::cerr << "[view] could not open a browser: open " << url << " yourself\n";
  // Ctrl-C or SIGTERM: stop serving and return 0.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  std::thread serving([&http] { http.Run(); });
  int signal_number = 0;
  sigwait(&stop_signals, &signal_number);
  std::cerr << "[view] stopping\n";
  http.Stop();
  serving.join();
  return 0;
}

}  // namespace scenic::cli

#pragma once
// A paonavd workflow without sockets, for the fuzz targets that feed it
// (IMU samples, commands): the real host pipeline at the default intrinsics,
// a state store in the scratch directory whose writes and removals go
// nowhere (an input must not leave state for the next one), and paonavd's
// default options. A fresh pipeline and workflow per input keep every input
// reproducible alone.
#include <cstdlib>
#include <memory>

#include "fuzz_support.h"
#include "paonav/daemon/workflow.h"
#include "paonav/host/pipeline.h"

namespace paonav::fuzz {

struct WorkflowRig {
  std::unique_ptr<host::Pipeline> pipeline;
  std::unique_ptr<daemon::Workflow> workflow;

  WorkflowRig() {
    auto p = host::Pipeline::create(host::PipelineOptions{});
    if (!p.ok()) std::abort();
    pipeline = std::move(p).value();
    workflow = std::make_unique<daemon::Workflow>(daemon::WorkflowOptions{}, pipeline.get(), store());
  }

  // Opened once (the directories and the host key are files): a store whose
  // writes go nowhere holds no state, so each rig's copy is a fresh one.
  static const daemon::StateStore& store() {
    static const daemon::StateStore s = [] {
      daemon::StateOptions so;
      so.unixNow = [] { return int64_t{1800000000}; };
      so.bootId = "fuzz";
      so.writeFile = [](const std::filesystem::path&, std::string_view) { return okStatus(); };
      so.removeFile = [](const std::filesystem::path&) { return okStatus(); };
      auto opened = daemon::StateStore::open(scratchDir() / "state", so);
      if (!opened.ok()) std::abort();
      return std::move(opened).value();
    }();
    return s;
  }
};

}  // namespace paonav::fuzz

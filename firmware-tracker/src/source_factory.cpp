// --camera SPEC -> a FrameSource. The simulated camera and image replay exist
// only in builds with PAONAV_TRACKER_SIM (OpenCV); elsewhere they say so.
#include "paonav/common/log.h"
#include "paonav/common/scenario.h"
#include "paonav/tracker/camera/libcamera_source.h"
#include "paonav/tracker/images/image_source.h"
#include "paonav/tracker/tracker_app.h"

#if PAONAV_TRACKER_SIM
#include "paonav/tracker/sim/sim_source.h"
#endif

namespace paonav::tracker {

bool simulationSupported() { return PAONAV_TRACKER_SIM != 0; }

Result<std::unique_ptr<FrameSource>> createFrameSource(const TrackerOptions& o, const Clock& clock) {
  PAONAV_TRY(validateOptions(o));
  const std::string& c = o.camera;
  if (c == "libcamera" || c.rfind("libcamera:", 0) == 0)
    return camera::createLibcameraSource(c == "libcamera" ? "" : c.substr(10), o.source);
  if (c.rfind("images:", 0) == 0)
    return images::createImageSource(c.substr(7), o.source, {o.imagesLoop, o.imagesResize}, clock);
  // sim or sim:FILE
#if PAONAV_TRACKER_SIM
  PAONAV_ASSIGN_OR_RETURN(Scenario scenario, Scenario::load(c == "sim" ? "" : c.substr(4)));
  const TimeNs epoch = resolveSimEpoch(o.simEpochNs, clock);
  PAONAV_LOG(kInfo, "sim") << "scenario '" << scenario.spec().name << "' (" << nsToSec(scenario.duration())
                           << " s), epoch " << epoch << " ns";
  PAONAV_ASSIGN_OR_RETURN(auto source, sim::SimSource::create(scenario, o.source, epoch, clock));
  return std::unique_ptr<FrameSource>(std::move(source));
#else
  return Error(ErrorCode::kUnsupported, "--camera " + c +
                                            " is not supported in this build (built without PAONAV_TRACKER_SIM, "
                                            "no OpenCV); use --camera libcamera");
#endif
}

}  // namespace paonav::tracker

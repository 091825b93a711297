#pragma once
// Factories of the concrete filters (private to the fusion module).

#include <memory>

#include "paonav/host/fusion/orientation_filter.h"

namespace paonav::host {

std::unique_ptr<OrientationFilter> makeMekfFilter(const FusionOptions& options);
std::unique_ptr<OrientationFilter> makePaperFilter(const FusionOptions& options);
std::unique_ptr<OrientationFilter> makeMarkerOnlyFilter(const FusionOptions& options);
std::unique_ptr<OrientationFilter> makeImuOnlyFilter(const FusionOptions& options);

}  // namespace paonav::host

#pragma once
// Files that must never be half-written (calibration, registration, the t0
// reference, BNO055 calibration profiles): write a temp file in the same
// directory, fsync it, rename over the target, fsync the directory.

#include <filesystem>
#include <string>

#include "paonav/common/result.h"

namespace paonav {

Status writeFileAtomic(const std::filesystem::path& path, std::string_view contents);
Result<std::string> readFile(const std::filesystem::path& path, size_t maxBytes = 16 << 20);

}  // namespace paonav

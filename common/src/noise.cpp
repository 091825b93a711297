#include "paonav/common/noise.h"

#include <cmath>

namespace paonav {

uint64_t mix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

uint64_t hashKey(uint64_t seed, uint64_t stream, uint64_t index) {
  return mix64(mix64(mix64(seed) ^ stream) ^ index);
}

double uniform01(uint64_t seed, uint64_t stream, uint64_t index) {
  return static_cast<double>(hashKey(seed, stream, index) >> 11) * (1.0 / 9007199254740992.0);
}

double gaussian(uint64_t seed, uint64_t stream, uint64_t index) {
  const uint64_t h = hashKey(seed, stream, index);
  const double u1 = (static_cast<double>(h >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  const double u2 = static_cast<double>(mix64(h) >> 11) * (1.0 / 9007199254740992.0);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

Vec3 gaussian3(uint64_t seed, uint64_t stream, uint64_t index) {
  return Vec3(gaussian(seed, stream, 3 * index), gaussian(seed, stream, 3 * index + 1),
              gaussian(seed, stream, 3 * index + 2));
}

}  // namespace paonav

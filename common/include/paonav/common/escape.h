#pragma once
// Text from outside (a file, a device, a peer) made fit for one journal or
// terminal line.

#include <cstddef>
#include <string>
#include <string_view>

namespace paonav {

// Printable ASCII as is, every other byte (control bytes, escape sequences,
// '\\') as \xNN, at most maxBytes of the input (then "... (N bytes)"): the
// text can neither forge a line nor move the cursor to rewrite one.
std::string escapeForLog(std::string_view text, size_t maxBytes = 120);

}  // namespace paonav

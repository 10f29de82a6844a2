#pragma once
/// printf-style formatting into a std::string, for the number formats the report, the run
/// folder and the plots write ("%.3f", "%.6g", "%.*f"): one helper instead of a char buffer
/// and snprintf in each file. The format is checked against the arguments at compile time.
#include <string>

namespace parallax {

/// snprintf into a string of exactly the formatted length (never truncated).
std::string printf_string(const char* format, ...) __attribute__((format(printf, 1, 2)));

}  // namespace parallax

#pragma once
// A quoted, escaped JSON string and a JSON number (null when not finite, since JSON has no
// NaN or infinity), for the report writers that still join JSON text by hand (bench/ and
// ros/cli's benchmark reports) and for the CSV cells of eval's reports. The eval, calibrate
// and synth-matrix reports are built with nlohmann::json (nlohmann-json3-dev).
#include <cmath>
#include <cstdio>
#include <string>

namespace seqloc::json {

inline std::string string(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// `digits` significant digits.
inline std::string number(double v, int digits = 10) {
  if (!std::isfinite(v)) return "null";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

}  // namespace seqloc::json

#pragma once
// How an encoder turns a position into an integer count, the one place both sides use: the
// simulated rig quantizes with it (sim/rig.cc, bundle/ideal_backend.cc) and the runtime's sub-count
// estimate (runtime/encoder_cell.h) reads the cell of positions a count stands for from it.
//
//   floor: count = floor(q / res), the position lies in [count, count + 1) res. A quadrature
//          counter is this: it counts the edges passed, relative to its zero.
//   round: count = round(q / res), the position lies in [count - 1/2, count + 1/2) res (an
//          absolute encoder or a counter whose zero was set half a count off).
// A vsds.rig/1 chain names it in "encoder": {"quantization": {"value": "floor"}} (optional,
// default floor: every rig file before the key existed floors).
#include <cmath>
#include <cstdint>
#include <string>

#include "common/enum_names.h"

namespace vsds {

enum class EncoderQuantization : uint8_t { kFloor = 0, kRound };

inline constexpr EncoderQuantization kAllEncoderQuantizations[] = {EncoderQuantization::kFloor,
                                                                   EncoderQuantization::kRound};

inline const char* ToString(EncoderQuantization q) {
  return q == EncoderQuantization::kRound ? "round" : "floor";
}

inline bool StringToEncoderQuantization(const std::string& name, EncoderQuantization* q) {
  const char* (*to_string)(EncoderQuantization) = ToString;
  return StringToEnum(name, kAllEncoderQuantizations, to_string, q);
}

// "\"floor\" or \"round\"", for messages.
inline std::string EncoderQuantizationNames() {
  const char* (*to_string)(EncoderQuantization) = ToString;
  return EnumNameList(kAllEncoderQuantizations, to_string, "\"");
}

// The count of position q (m or rad) for an encoder of resolution res (> 0).
inline int64_t QuantizeToCount(double q, double res, EncoderQuantization how) noexcept {
  const double x = q / res;
  return static_cast<int64_t>(how == EncoderQuantization::kRound ? std::round(x) : std::floor(x));
}

// The lower edge of count's cell in counts: the cell is [count + offset, count + offset + 1).
inline double CellLowerOffsetCounts(EncoderQuantization how) noexcept {
  return how == EncoderQuantization::kRound ? -0.5 : 0.0;
}

// What the runtime feeds its observer from the counts (runtime/encoder_cell.h): the counts' values
// ("none") or a sub-count estimate inside each count's cell ("cell"). The controller config's
// "encoder_interpolation" (config/controller_config.h; absent: none).
enum class EncoderInterpolation : uint8_t { kNone = 0, kCell };

inline constexpr EncoderInterpolation kAllEncoderInterpolations[] = {EncoderInterpolation::kNone,
                                                                     EncoderInterpolation::kCell};

inline const char* ToString(EncoderInterpolation e) {
  return e == EncoderInterpolation::kCell ? "cell" : "none";
}

inline bool StringToEncoderInterpolation(const std::string& name, EncoderInterpolation* e) {
  const char* (*to_string)(EncoderInterpolation) = ToString;
  return StringToEnum(name, kAllEncoderInterpolations, to_string, e);
}

// "\"none\" or \"cell\"", for messages.
inline std::string EncoderInterpolationNames() {
  const char* (*to_string)(EncoderInterpolation) = ToString;
  return EnumNameList(kAllEncoderInterpolations, to_string, "\"");
}

}  // namespace vsds

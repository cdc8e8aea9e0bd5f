#pragma once
// Internal. `--order auto`, shared by the SISO and MIMO paths: identify every order 1..max_order,
// keep the one with the best validation fit (or the lowest AIC when there is no validation log),
// and the table of all of them. An order whose identification fails stays in the table with NaN
// entries.
#include <string>
#include <utility>
#include <vector>

#include "common/error.h"
#include "identify/identify.h"

namespace vsds::identify {

// Candidate: default-constructible, with `summary.estimation_percent`,
// `summary.validation_percent` and `aic`. identify_order(n) returns the candidate of order n or
// throws ComputationError.
template <typename Candidate, typename IdentifyOrder>
Candidate SelectOrder(int max_order, bool by_validation, IdentifyOrder identify_order,
                      std::vector<OrderCandidate>* table) {
  std::vector<Candidate> cands;
  table->clear();
  int best = -1;
  for (int n = 1; n <= max_order; ++n) {
    OrderCandidate oc;
    oc.order = n;
    try {
      cands.push_back(identify_order(n));
    } catch (const ComputationError&) {
      table->push_back(oc);  // NaN entries: this order failed
      cands.emplace_back();
      continue;
    }
    const Candidate& c = cands.back();
    oc.estimation_percent = c.summary.estimation_percent;
    oc.validation_percent = c.summary.validation_percent;
    oc.aic = c.aic;
    table->push_back(oc);
    const int i = static_cast<int>(cands.size()) - 1;
    if (best < 0 || (by_validation ? oc.validation_percent > (*table)[best].validation_percent
                                   : oc.aic < (*table)[best].aic)) {
      best = i;
    }
  }
  if (best < 0) {
    throw ComputationError("identify: no order in 1.." + std::to_string(max_order) +
                           " gave a model");
  }
  (*table)[best].selected = true;
  return std::move(cands[best]);
}

}  // namespace vsds::identify

#pragma once
// The monitor's one page (HTML + JavaScript, compiled into the binary): live plots (dygraphs),
// the run's state and timing, the live-change form and the stop / wind-off buttons; over a
// finished log (`vsds view`) the same plots with zoom and the live changes marked.
namespace vsds::monitor {
const char* PageHtml();
}  // namespace vsds::monitor

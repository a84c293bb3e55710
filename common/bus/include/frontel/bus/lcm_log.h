#pragma once
// LCM log files (lcm-logger's format) before lcm::LogFile reads them. LCM's
// reader allocates what each event header claims, so a truncated or hostile
// file could make it allocate far more than the file holds: the events are
// framed here first, and readers stop before the first one that does not fit.

#include <cstdint>
#include <string>

namespace frontel {

/// Longest channel name an event may claim, bytes (LCM's own limit is 63).
inline constexpr int32_t kMaxLogChannelBytes = 256;

/// The number of whole events at the start of the LCM log at `path`: each
/// with the sync word, a channel of 1..kMaxLogChannelBytes bytes and data
/// that fit in what is left of the file. `problem` (if not null) gets what
/// stopped the count at that event ("" when the file ends after a whole
/// event): a truncated last event, as a killed logger leaves, or a header
/// that lies. Throws std::runtime_error when the file cannot be opened.
int64_t CountWholeLogEvents(const std::string& path, std::string* problem = nullptr);

}  // namespace frontel

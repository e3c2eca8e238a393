#pragma once
/// \file
/// Resumable run files shared by the multi-seed experiments (racetrack Figure 2, fishery
/// Figures 3/4): a first line "# <fingerprint>" naming every setting, the run's content, and a
/// last line "# checksum fnv1a64=<16 hex digits>" over every byte before it. A file is resumed
/// only if its fingerprint matches and its checksum holds; check_run_file says why not.
/// Plus the parallel pool that runs independent jobs (results by index, so nothing depends on
/// the thread count or the scheduling).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace qdecomp::experiments {

/// FNV-1a, 64 bits: a checksum against edits and truncation (not against an adversary).
std::uint64_t fnv1a64(std::string_view data);
/// body + "# checksum fnv1a64=...\n" (body must end in a newline).
std::string with_checksum(std::string body);
/// The text before the checksum line if the checksum matches, else nullopt.
std::optional<std::string_view> checked_body(std::string_view text);
/// The most bytes a run file may hold (the largest, a racetrack run's, is a few MB).
inline constexpr std::uintmax_t kMaxRunFileBytes = std::uintmax_t{1} << 30;
/// The bytes of the run file at `path`, nullopt if there is none; InputError if it is not a
/// regular file (a FIFO, a device, a link to one) or larger than kMaxRunFileBytes.
std::optional<std::string> read_run_file(const std::filesystem::path& path);
/// "key=value" fields of a fingerprint, in order.
std::vector<std::pair<std::string, std::string>> fingerprint_fields(const std::string& fp);

/// Whether an existing run file can be resumed. other_settings: "written with other settings:
/// episodes=300 (now 4000), ..." (the differing fields of the fingerprints); altered: its
/// checksum does not match (a number edited by hand); both are refused unless --force.
/// unverifiable: not a run file of this kind (the fingerprint's text before the first ';'),
/// or no checksum (an earlier version, or cut short): nothing in it can be trusted or lost,
/// so it is recomputed.
struct RunFileCheck {
  enum Kind { ok, other_settings, altered, unverifiable } kind = ok;
  std::string why;
};
RunFileCheck check_run_file(const std::string& text, const std::string& fingerprint);

/// Before any work on the run files of one experiment in `dir` (created): removes the run
/// files qdecomp wrote (named "*-seed*.csv", checksum holding) that are not among `planned`
/// (file name, fingerprint), saying so, and leaves any other file, saying so; then, unless `force`,
/// throws an InputError naming the first planned file that exists but cannot be resumed (other
/// settings, or altered), and announces the unverifiable ones (they are recomputed).
/// `folder_option` names the option that chose `dir`, for the message.
void prepare_run_files(const std::filesystem::path& dir,
                       const std::vector<std::pair<std::string, std::string>>& planned, bool force,
                       const std::function<void(const std::string&)>& say,
                       const std::string& folder_option = "--output");

/// Shortest text that reads back to the same double ("nan" for NaN), and the inverses
/// (whole string, nothing else).
std::string g17(double x);
bool parse_double(const std::string& t, double& x);
bool parse_int(const std::string& t, std::int64_t& x);
bool parse_int(const std::string& t, int& x);
/// Splits one CSV line at commas (no quoting: run files hold numbers and names only).
std::vector<std::string> split_commas(const std::string& line);

}  // namespace qdecomp::experiments

#pragma once
/// \file
/// Ctrl-C for the resumable experiments (`reproduce racetrack`, `reproduce fishery`): the first
/// SIGINT/SIGTERM sets a flag that the runs poll between test blocks (finished runs stay on
/// disk); a second one removes the temporary files of unfinished writes and dies.
namespace qdecomp::cli {

/// Clears the flag and installs the handlers.
void catch_interrupts();
/// Restores the default handlers.
void release_interrupts();
/// Whether an interrupt arrived since catch_interrupts().
bool interrupt_requested();

}  // namespace qdecomp::cli

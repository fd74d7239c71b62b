#pragma once
// Ceres's own log lines (glog) on the command line.
//
// Ceres reports why a solve ended in its Summary, which Tessera keeps (a
// start's `message` in fit.json), and through glog as well: Ceres 2.1 logs
// "Terminating: Residual and Jacobian evaluation failed." at ERROR level
// even with Solver::Options::logging_type = SILENT, and glog, not
// initialised by a program that does not use it, prefixes its first line
// with a warning of its own. In a batch's progress lines that is noise in
// another format with nothing the summary lacks, so `tessera` turns it off
// at start-up. Process-wide (glog's minimum severity); not thread-safe
// against solves running at the same time: call it before any.

namespace tessera {

// enabled = false: glog drops every message below FATAL (Ceres's
// termination lines included); true: glog's default minimum severity
// (INFO: every message Ceres logs is written).
void SetCeresLogging(bool enabled);

}  // namespace tessera

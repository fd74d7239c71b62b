#pragma once
// The files `tessera indent` writes for one trial of an indentation site
// (fixtures/indentation_rig.h), atomically (io/atomic_file.h):
//   DIR/<trial>.csv   time_s, force_N, depth_mm, reaction_N, contacts: the
//                     series (fixtures/indentation_rig.h), on the output
//                     grid and ending at the run's end state
//   DIR/<trial>.json  the site's rig (layer, indenter, contact law, and the
//                     bond's parameters where the pieces are bonded),
//                     the run's summary, and the Hertz and Waters moduli
//                     (fixtures/indentation_moduli.h) at the run's end
//                     state (the profile's end: IndentationSummary::end_*,
//                     also the CSV's last row) and, where the trial gives
//                     the thesis's depth
//                     (Table 11), at that depth under the same load; and
//                     any sections the caller adds (`tessera indent
//                     --fit-stiffness`: "stiffness_fit").
// Units in the key names (mm, N, MPa).
#include <string>
#include <utility>
#include <vector>

#include "fixtures/indentation_rig.h"
#include "fixtures/indentation_site.h"
#include "io/json_writer.h"

namespace tessera {

// Returns the paths written.
std::vector<std::string> WriteIndentationExport(const std::string& dir,
                                                const IndentationSiteDescription& site,
                                                const IndentationTrialDescription& trial,
                                                const IndentationOptions& options,
                                                const IndentationResult& result,
                                                const std::vector<std::pair<std::string, JsonValue>>&
                                                    extra_sections = {});

const char* IndentationTerminationName(IndentationTermination t);

}  // namespace tessera

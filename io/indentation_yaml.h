#pragma once
// Loader for indentation-site YAML files (specimens/cartilage/*.yaml; the
// schema is specimens/SCHEMA.md, "Indentation sites"). Keys carry the
// thesis's units (thickness_mm, radius_mm, stiffness_N_per_mm_pow); this
// loader converts them to SI. Errors throw SpecimenYamlError (io/
// specimen_yaml.h) with file, line, column and key, as the specimen loader.
#include <string>

#include "fixtures/indentation_site.h"

namespace tessera {

IndentationSiteDescription LoadIndentationSiteYaml(const std::string& path);

// Parses `text`; `source_name` is used in messages and as source_file.
IndentationSiteDescription ParseIndentationSiteYaml(const std::string& text,
                                                    const std::string& source_name);

}  // namespace tessera

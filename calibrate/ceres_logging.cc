#include "calibrate/ceres_logging.h"

#include <glog/logging.h>

namespace tessera {

void SetCeresLogging(bool enabled) {
  FLAGS_minloglevel = enabled ? google::GLOG_INFO : google::GLOG_FATAL;
}

}  // namespace tessera

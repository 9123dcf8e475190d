#include "irmocap/util/build_features.h"

#include "irmocap/util/build_config.h"  // generated: IRMOCAP_WITH_*
#if IRMOCAP_WITH_LIBDEFLATE
#include <libdeflate.h>
#endif

namespace irmocap {

std::vector<BuildFeature> BuildFeatures() {
  std::vector<BuildFeature> features;
#if IRMOCAP_WITH_ARAVIS
  features.push_back({"aravis", true, "GigE Vision / USB3 Vision cameras (Aravis " IRMOCAP_ARAVIS_VERSION ")"});
#else
  features.push_back({"aravis", false, "GigE Vision / USB3 Vision cameras (built without Aravis)"});
#endif
#if IRMOCAP_WITH_DDS
  features.push_back({"dds", true, "camera nodes and the dds: source (Cyclone DDS " IRMOCAP_CYCLONEDDS_VERSION ")"});
#else
  features.push_back({"dds", false, "camera nodes and the dds: source (built without Cyclone DDS)"});
#endif
#if IRMOCAP_WITH_LIBDEFLATE
  features.push_back({"libdeflate", true, "fast PNG compression in the recorder (libdeflate " LIBDEFLATE_VERSION_STRING ")"});
#else
  features.push_back({"libdeflate", false, "fast PNG compression in the recorder (built without libdeflate: zlib)"});
#endif
  return features;
}

}  // namespace irmocap

#include "services/executive/service/task_config.h"

#include "frontel/bus/lcm_conversions.h"

namespace frontel::executive {

std::vector<poi_t> PoisToLcm(const std::vector<Poi>& pois) {
  std::vector<poi_t> out;
  for (const Poi& p : pois) out.push_back(PoiToLcm(p));
  return out;
}

int8_t MethodToLcm(ScoringMethod method) {
  switch (method) {
    case ScoringMethod::kSrp:
      return score_request_t::METHOD_SRP;
    case ScoringMethod::kRcp:
      return score_request_t::METHOD_RCP;
    case ScoringMethod::kRcv:
      return score_request_t::METHOD_RCV;
    case ScoringMethod::kOracle:
      return score_request_t::METHOD_ORACLE;
    case ScoringMethod::kRandom:
      break;
  }
  return score_request_t::METHOD_INVALID;
}

}  // namespace frontel::executive

#pragma once
// The procman channels (config/system.yaml channels.pm_*).

#include <string>

#include "frontel/common/system_config.h"

namespace frontel::procman {

struct ProcmanChannels {
  std::string info = "PM_INFO";
  std::string orders = "PM_ORDERS";
  std::string orders_sig = "PM_ORDERS_SIG";  ///< frontel's signature extension
  std::string info_sig = "PM_INFO_SIG";      ///< frontel's signature extension
  std::string discover = "PM_DISCOVER";
  std::string output = "PM_OUTPUT";

  static ProcmanChannels From(const ChannelNames& names) {
    return {names.pm_info,     names.pm_orders,   names.pm_orders_sig,
            names.pm_info_sig, names.pm_discover, names.pm_output};
  }
};

}  // namespace frontel::procman

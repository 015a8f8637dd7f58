// The backends' factories, for makePublisher().
#pragma once

#include "dtt/publish/publisher.hpp"

namespace dtt::publish::detail {
std::unique_ptr<Publisher> makeMqtt(const Settings& settings, ConnectionCallback on_change);
#ifdef DTT_HAVE_KAFKA
std::unique_ptr<Publisher> makeKafka(const Settings& settings, ConnectionCallback on_change);
#endif
// "gst-dtt-<pid>-<n>": unique per process and publisher.
std::string defaultClientId();
// errno's text for MOSQ_ERR_ERRNO, the library's otherwise.
}  // namespace dtt::publish::detail

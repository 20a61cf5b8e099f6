#include "server/mavlink/mavlink_messages.hpp"

namespace phui::mavlink {

std::span<const FieldInfo> field_infos(uint32_t msgid) {
  std::span<const FieldInfo> out;
  for_each_message_type([&]<class M>(std::type_identity<M>) {
    if (M::kId == msgid) out = kFieldInfos<M>;
  });
  return out;
}

}  // namespace phui::mavlink

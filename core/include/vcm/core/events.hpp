// The event text of one control step (log.csv's `event` column): parts joined by "; ".
#pragma once

#include <string>

namespace vcm {

/// Appends `more` to *event with "; " between them; nothing when `more` is empty.
inline void join_event(std::string* event, const std::string& more) {
  if (more.empty()) return;
  if (!event->empty()) *event += "; ";
  *event += more;
}

}  // namespace vcm

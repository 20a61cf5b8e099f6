#pragma once
// The protocol's JSON Schemas (server/schema/*.json), embedded at build time by
// embed_schemas.cmake, so that the Foxglove advertisement can carry them and a running
// server needs no files. Thread-safe (immutable).
#include <string>
#include <string_view>
#include <vector>

namespace phui::server {

struct EmbeddedSchema {
  const char* name;  // file name without .json: "vehicle_frame"
  const char* text;  // the schema document
};

const std::vector<EmbeddedSchema>& embedded_schemas();

// The schema text called `name`, or "" if there is none.
inline std::string_view find_schema(std::string_view name) {
  for (const auto& s : embedded_schemas())
    if (name == s.name) return s.text;
  return {};
}

}  // namespace phui::server

// One declaration per mission option: its name, the kind of its value (the member it sets), the
// values it accepts, and its help text. Every surface that names mission options reads this list
// instead of its own: the experiment's command line, JSON configs and --help (cli/), the study's
// key check (through the command line's table), the server's configure request and reply
// (server/), and MissionOptions::Check. Defaults stay where they are declared, in the struct's
// initialisers (mission_options.h); this list only points at the members.
//
// A name is the member's name: configure's key as it is (`min_covisible_share`), the command
// line's and a config's with dashes (`--min-covisible-share`). Text and JSON forms are the
// adapters' business (cli/, server/); this header holds no parsing.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "geometry/option_check.h"
#include "mission/mission_options.h"

namespace scenic {

// The member an option sets, which is also the kind of its value.
using MissionMember = std::variant<double MissionOptions::*, int MissionOptions::*, bool MissionOptions::*,
                                   std::uint64_t MissionOptions::*, StateSpace MissionOptions::*,
                                   ViewGain MissionOptions::*>;

struct MissionOptionField {
  std::string name;      // the member's name (configure's key; the command line's with dashes)
  std::string argument;  // how --help shows the value: "M", "N", "on|off", "yaw|se2|se3", ...
  std::string help;      // one line
  MissionMember member;
  // Numbers and integers: the values MissionOptions::Check accepts. None: any value of the kind
  // (switches, choices, the seed).
  std::optional<OptionRange> range;
  std::string note;  // what a special value means, for the help and the failure ("0: no check")
};

// Every option of MissionOptions but the camera (a structure, configure's `camera` object) and the
// region (the experiment's --bounds, a box), in the order --help lists them.
const std::vector<MissionOptionField>& MissionOptionFields();

// The field called `name`, or nullptr.
const MissionOptionField* FindMissionOption(const std::string& name);

// The field's value in `o` as a number, for the range check (NaN for switches and choices).
double NumericValue(const MissionOptionField& field, const MissionOptions& o);

}  // namespace scenic

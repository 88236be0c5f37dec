// quatvk compose of the rigid-transform kinds (cmd_compose_rigid.cpp), called by cmdCompose.
#pragma once

#include <string>

#include "commands.hpp"
#include "convert_kinds.hpp"

namespace quatvk::cli {

/// a * b of rows of the rigid kind `kind` (pose, matrix4, exp, dualquat), a file of one row
/// used for every row of the other; writes outPath atomically (TableWriter::commit).
int composeRigid(Backend& be, const KindInfo& kind, const std::string& pa, const std::string& pb,
                 const std::string& outPath);

}  // namespace quatvk::cli

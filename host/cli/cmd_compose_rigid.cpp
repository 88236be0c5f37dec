// quatvk compose --kind pose|matrix4|exp|dualquat: rigid composition a * b (b applied first: p' =
// R_a (R_b p + t_b) + t_a), rows read and written as `quatvk convert` reads and writes the kind
// (through poses: convert_kinds.hpp).
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "commands.hpp"
#include "compose_rigid.hpp"
#include "convert_kinds.hpp"
#include "paired_chunks.hpp"
#include "quatvk/pose.hpp"

namespace quatvk::cli {

int composeRigid(Backend& be, const KindInfo& kind, const std::string& pa, const std::string& pb,
                 const std::string& outPath) {
    const std::size_t cols = kind.columns();
    TableReader ra(pa, {{cols}, false, false, kind.description, true});
    TableReader rb(pb, {{cols}, false, false, kind.description, true});
    const bool npyOut = TableWriter::isNpy(outPath);
    std::size_t chunk = streamChunkRows();
    if (!streamableOutput(outPath) || (npyOut && !pairedRows(ra, rb))) chunk = std::numeric_limits<std::size_t>::max();
    auto mismatch = [&](std::size_t na, std::size_t nb) {
        return ra.source() + " has " + std::to_string(na) + " rows and " + rb.source() + " has " + std::to_string(nb) +
               "; they must match, or one must have a single row";
    };
    // Two conversions and a composition: twice the kind's conversion tolerance.
    std::optional<Checker> checker;
    if (be.check()) checker.emplace(std::string(kind.checkWhat) + " of the composition", 2 * kind.tolerance());
    std::unique_ptr<TableWriter> writer;
    std::vector<float> flat;
    const EulerSeq seq;
    pairedChunks(ra, rb, chunk, true, mismatch, [&](const Table& ta, const Table& tb, bool aOne, bool bOne) {
        Inputs ia, ib;
        kind.read(ta, false, ia);
        kind.read(tb, false, ib);
        const std::size_t n = std::max(ta.rows, tb.rows);
        Outputs<float> out;
        if (be.cpu()) {
            std::vector<Pose> a, b, c(n);
            kind.toPoseF(ia, a);
            kind.toPoseF(ib, b);
            cpu::poseCompose<float>(a, b, c);
            kind.fromPoseF(c, out);
        } else {
            OutVec<Pose> a, b, c(n);
            kind.toPoseGpu(be.ctx(), ia, a);
            kind.toPoseGpu(be.ctx(), ib, b);
            gpu::poseCompose(be.ctx(), a, b, c);
            kind.fromPoseGpu(be.ctx(), c, out);
        }
        const Table& lead = (!aOne || bOne) ? ta : tb;  // the input whose rows the output follows
        if (checker) {
            std::vector<Posed> a, b, c(n);
            kind.toPoseD(ia, a);
            kind.toPoseD(ib, b);
            cpu::poseCompose<double>(a, b, c);
            Outputs<double> ref;
            kind.fromPoseD(c, ref);
            checkRows(kind, out, ref, seq, lead.source, *checker, lead.firstRow);
        }
        const std::span<const float> values = flatten(kind, out, false, flat);
        requireFinite(values, cols, lead, "composed transform", "the translation overflows float32 (3.4e38)");
        if (!writer)
            writer = std::make_unique<TableWriter>(
                outPath, cols, npyOut ? std::optional<std::size_t>(pairedRows(ra, rb).value_or(n)) : std::nullopt);
        writer->append(values);
    });
    if (checker) checker->finish(be.ranOn());
    if (!writer) writer = std::make_unique<TableWriter>(outPath, cols, std::optional<std::size_t>(0));
    writer->commit();
    return kOk;
}

}  // namespace quatvk::cli

// Two inputs read in step (quatvk compose, rotate: cmd_convert.cpp; compose of rigid kinds:
// cmd_compose_rigid.cpp).
#pragma once

#include <cstddef>
#include <optional>

#include "commands.hpp"
#include "io/table.hpp"

namespace quatvk::cli {

/// Two inputs read in step, chunk after chunk (the same number of rows from each; a reader
/// returns fewer than asked only at its end): rows pair up, or an input of a single row (`a`
/// always may be one, `b` when bMayBroadcast) goes with every row of the other. body(a, b, aOne,
/// bOne) gets each pair of chunks. Rows that do not pair up throw InputError(mismatch(rows of a,
/// rows of b)), the totals counted to the end of both inputs.
template <class Mismatch, class Body>
void pairedChunks(TableReader& ra, TableReader& rb, std::size_t chunk, bool bMayBroadcast, const Mismatch& mismatch,
                  const Body& body) {
    const auto ta = ra.totalRows(), tb = rb.totalRows();
    if (ta && tb && *ta != *tb && *ta != 1 && !(bMayBroadcast && *tb == 1)) throw InputError(mismatch(*ta, *tb));
    Table a, b;
    bool ha = ra.next(a, chunk), hb = rb.next(b, chunk);
    auto fail = [&]() {
        std::size_t na = a.firstRow + a.rows, nb = b.firstRow + b.rows;
        Table rest;
        while (ra.next(rest, chunk)) na += rest.rows;
        while (rb.next(rest, chunk)) nb += rest.rows;
        throw InputError(mismatch(na, nb));
    };
    const bool aOne = ha && a.rows == 1 && chunk > 1;  // fewer rows than asked: the whole input
    const bool bOne = bMayBroadcast && hb && b.rows == 1 && chunk > 1;
    if (aOne) {
        for (; hb; hb = rb.next(b, chunk)) body(a, b, true, bOne);
    } else if (bOne) {
        for (; ha; ha = ra.next(a, chunk)) body(a, b, false, true);
    } else {
        while (ha || hb) {
            if (!ha || !hb || a.rows != b.rows) fail();
            body(a, b, false, false);
            ha = ra.next(a, chunk);
            hb = rb.next(b, chunk);
        }
    }
}

/// Rows of a paired output for a .npy header (known when both inputs are .npy).
inline std::optional<std::size_t> pairedRows(const TableReader& ra, const TableReader& rb) {
    const auto ta = ra.totalRows(), tb = rb.totalRows();
    if (!ta || !tb) return std::nullopt;
    return *ta == 1 ? *tb : *ta;
}

}  // namespace quatvk::cli

// The private state (Impl) of the public Context, SlerpWorkspace and AlignWorkspace, for the
// library's own code and its tests: the public headers declare ImplAccess a friend and offer no
// accessor of their own.
#pragma once

namespace quatvk::detail {

struct ImplAccess {
    template <class T> static typename T::Impl& of(T& x) { return *x.impl_; }
};

/// x's Impl (Context::Impl: vk/context.hpp; SlerpWorkspace::Impl: ops/slerp_common.hpp;
/// AlignWorkspace::Impl: ops/reduce.hpp).
template <class T> typename T::Impl& implOf(T& x) { return ImplAccess::of(x); }

}  // namespace quatvk::detail

// SafeHandles over the C ABI's opaque handles: released exactly once, also by the finalizer,
// and never used after release (the library would answer AF_ERR_HANDLE anyway).
using System;
using System.Runtime.InteropServices;

namespace Angioforce
{
    public sealed class SimHandle : SafeHandle
    {
        public SimHandle() : base(IntPtr.Zero, true) { }
        public override bool IsInvalid { get { return handle == IntPtr.Zero; } }
        protected override bool ReleaseHandle() { return Native.af_sim_destroy(handle) == 0; }
    }

    public sealed class SessionHandle : SafeHandle
    {
        public SessionHandle() : base(IntPtr.Zero, true) { }
        public override bool IsInvalid { get { return handle == IntPtr.Zero; } }
        protected override bool ReleaseHandle() { return Native.af_session_destroy(handle) == 0; }
    }
}

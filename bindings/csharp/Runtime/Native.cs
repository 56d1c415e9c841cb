// P/Invoke declarations of include/angioforce/angioforce.h (C ABI version 1). The library name
// is a plain "angioforce": libangioforce.so / angioforce.dll / libangioforce.dylib, found by
// Unity in the package's Plugins folder, or through LD_LIBRARY_PATH under Mono.
using System;
using System.Runtime.InteropServices;

namespace Angioforce
{
    /// <summary>Status codes of the C ABI.</summary>
    public enum Status
    {
        Ok = 0,
        NullPointer = -1,
        InvalidHandle = -2,
        WrongSize = -3,
        BadInput = -4,
        BadArgument = -5,
        WrongState = -6,
        DeviceError = -7,
        Internal = -8,
    }

    /// <summary>One step's report: every column of the trace CSV. SI units.</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct Report
    {
        public double T;              // [s]
        public double Insertion;      // [m]
        public double Rotation;       // [rad]
        public double TipX, TipY, TipZ; // [m]
        public double FCollision;     // [N]
        public double FFriction;      // [N]
        public double FBlood;         // [N]
        public double FViscous;       // [N]
        public double FSum;           // [N]
        public double FFused;         // [N]
        public double FProximal;      // [N] > 0 resists insertion
        public double TorqueProximal; // [N m]
        public double MaxDeformation; // [m]
        public int Contacts;
        public uint Events;
        public double TipRotation;    // [rad] tip's material frame about its tangent
        public int TipBranch;         // centerline branch of the tip, -1 in the sheath
        public uint Reserved;         // always 0
    }

    /// <summary>The latest state of a running session.</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct Snapshot
    {
        public ulong Tick;
        public double T;               // [s]
        public Report Report;
        public double InsertionSpeed;  // [m/s]
        public double ForceCommand;    // [N] commanded to the device after safety
        public double TorqueCommand;   // [N m]
        public double W0, W1, W2, W3;  // fusion weights (collision, friction, blood, viscous)
        public int TipBranch;
        public double TipArcLength;    // [m]
        public int Link;               // 0 virtual, 1 handshake, 2 connected, 3 link lost
        public int Run;                // 0 running, 1 paused, 2 stopped
        public int ForceWarning;
        public int NodeCount;
        public ulong FramesDropped;
        public ulong Overruns;
        public double PeriodP99;       // [s]
        public double ComputeP99;      // [s]
    }

    /// <summary>What a host-driven device last received.</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct HostForce
    {
        public double Force;   // [N] after clamp, slew limit and watchdog
        public double Torque;  // [N m]
        public uint Flags;     // 1 link lost, 2 clamped, 4 slew limited, 8 fault
        public int Connected;  // 1 while the session accepts the host's motion
        public ulong Commands; // force commands received so far
    }

    [StructLayout(LayoutKind.Sequential)]
    internal struct SessionOptionsNative
    {
        public UIntPtr StructSize;
        public IntPtr Scenario;
        public IntPtr Overrides;
        public UIntPtr OverrideCount;
        public IntPtr Device;
        public double Rate;
        public double Duration;
        public IntPtr WeightsPath;
        public double MaxForce;
        public double MaxTorque;
        public double ForceSlew;
        public double TorqueSlew;
        public double Watchdog;
        public int Feedback;
        public int Realtime;
        public int PlayTrajectory;
        public IntPtr RecordPath;
    }

    internal static class Native
    {
        internal const string Lib = "angioforce";
        internal const int AbiVersion = 1;

        [DllImport(Lib)] internal static extern int af_abi_version();
        [DllImport(Lib)] internal static extern IntPtr af_version();
        [DllImport(Lib)] internal static extern IntPtr af_last_error();
        [DllImport(Lib)] internal static extern IntPtr af_status_name(int status);

        [DllImport(Lib)]
        internal static extern int af_sim_create(string scenario, string[] overrides, UIntPtr n,
                                                 out SimHandle sim);
        [DllImport(Lib)]
        internal static extern int af_sim_create_json(string json, string[] overrides, UIntPtr n,
                                                      out SimHandle sim);
        [DllImport(Lib)] internal static extern int af_sim_destroy(IntPtr sim);
        [DllImport(Lib)] internal static extern int af_sim_reset(SimHandle sim);
        [DllImport(Lib)] internal static extern int af_sim_step(SimHandle sim, double insertion, double rotation);
        [DllImport(Lib)]
        internal static extern int af_sim_run(SimHandle sim, double[] inputs, UIntPtr nSteps,
                                              [Out] Report[] reports, UIntPtr capacity);
        [DllImport(Lib)]
        internal static extern int af_sim_trajectory(SimHandle sim, [Out] double[] inputs,
                                                     UIntPtr capacitySteps, out UIntPtr nSteps);
        [DllImport(Lib)] internal static extern int af_sim_report(SimHandle sim, out Report report, UIntPtr size);
        [DllImport(Lib)] internal static extern int af_sim_dt(SimHandle sim, out double dt);
        [DllImport(Lib)] internal static extern int af_sim_node_count(SimHandle sim, out int n);
        [DllImport(Lib)] internal static extern int af_sim_nodes(SimHandle sim, [Out] double[] xyz, UIntPtr capacity);
        [DllImport(Lib)]
        internal static extern int af_sim_frames(SimHandle sim, [Out] double[] frames, UIntPtr framesCapacity,
                                                 [Out] double[] radius, UIntPtr radiusCapacity);
        [DllImport(Lib)]
        internal static extern int af_sim_surface(SimHandle sim, [Out] float[] vertices, UIntPtr vCapacity,
                                                  [Out] uint[] triangles, UIntPtr tCapacity,
                                                  out UIntPtr nVertices, out UIntPtr nTriangles);
        [DllImport(Lib)] internal static extern int af_sim_centerline_branches(SimHandle sim, out int n);
        [DllImport(Lib)]
        internal static extern int af_sim_centerline(SimHandle sim, int branch, [Out] double[] xyzr,
                                                     UIntPtr capacity, out UIntPtr nPoints, out int parent);
        [DllImport(Lib)] internal static extern int af_sim_load_weights(SimHandle sim, string path);
        [DllImport(Lib)] internal static extern int af_sim_set_weights(SimHandle sim, double[] w, UIntPtr n);
        [DllImport(Lib)] internal static extern int af_sim_weights(SimHandle sim, [Out] double[] w, UIntPtr n);

        [DllImport(Lib)] internal static extern int af_session_options_init(ref SessionOptionsNative o, UIntPtr size);
        [DllImport(Lib)] internal static extern int af_session_create(ref SessionOptionsNative o, out SessionHandle s);
        [DllImport(Lib)] internal static extern int af_session_start(SessionHandle s);
        [DllImport(Lib)] internal static extern int af_session_stop(SessionHandle s);
        [DllImport(Lib)] internal static extern int af_session_wait(SessionHandle s, double timeout, out int stopped);
        [DllImport(Lib)] internal static extern int af_session_destroy(IntPtr s);
        [DllImport(Lib)] internal static extern int af_session_pause(SessionHandle s, int paused);
        [DllImport(Lib)]
        internal static extern int af_session_keys(SessionHandle s, int push, int pull, int ccw, int cw);
        [DllImport(Lib)] internal static extern int af_session_snapshot(SessionHandle s, out Snapshot snap, UIntPtr size);
        [DllImport(Lib)]
        internal static extern int af_session_nodes(SessionHandle s, [Out] double[] xyz, UIntPtr capacity, out int n);
        [DllImport(Lib)] internal static extern int af_session_host_write(SessionHandle s, double insertion, double rotation);
        [DllImport(Lib)] internal static extern int af_session_host_read(SessionHandle s, out HostForce f, UIntPtr size);

        internal static string LastError()
        {
            return Marshal.PtrToStringAnsi(af_last_error()) ?? "";
        }

        /// <summary>Throws AngioforceException for a failed status.</summary>
        internal static void Check(int status)
        {
            if (status != 0) throw new AngioforceException((Status)status, LastError());
        }
    }
}

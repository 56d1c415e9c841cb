// A simulation the caller steps (headless, or one step per FixedUpdate). One thread at a time.
using System;
using System.Runtime.InteropServices;

namespace Angioforce
{
    public sealed class Simulation : IDisposable
    {
        readonly SimHandle handle_;

        /// <summary>Library release, e.g. "0.1.0".</summary>
        public static string Version { get { return Marshal.PtrToStringAnsi(Native.af_version()); } }

        /// <summary>A built-in scenario name or a scenario file path, with "key.path=value"
        /// overrides. Throws AngioforceException with the engine's message.</summary>
        public Simulation(string scenario, params string[] overrides)
        {
            CheckAbi();
            if (scenario == null) throw new ArgumentNullException("scenario");
            SimHandle h;
            int rc = Native.af_sim_create(scenario, overrides, (UIntPtr)(overrides == null ? 0 : overrides.Length), out h);
            handle_ = Adopt(rc, h);
        }

        Simulation(SimHandle h) { handle_ = h; }

        /// <summary>From the scenario's JSON text.</summary>
        public static Simulation FromJson(string json, params string[] overrides)
        {
            CheckAbi();
            if (json == null) throw new ArgumentNullException("json");
            SimHandle h;
            int rc = Native.af_sim_create_json(json, overrides, (UIntPtr)(overrides == null ? 0 : overrides.Length), out h);
            return new Simulation(Adopt(rc, h));
        }

        static SimHandle Adopt(int rc, SimHandle h)
        {
            if (rc != 0)
            {
                string msg = Native.LastError();
                h.SetHandleAsInvalid();
                throw new AngioforceException((Status)rc, msg);
            }
            return h;
        }

        internal static void CheckAbi()
        {
            int abi = Native.af_abi_version();
            if (abi != Native.AbiVersion)
                throw new AngioforceException(Status.Internal, "libangioforce has ABI version " + abi +
                                              ", this binding needs " + Native.AbiVersion);
        }

        public void Dispose() { handle_.Dispose(); }

        /// <summary>[s] time step.</summary>
        public double Dt { get { double dt; Native.Check(Native.af_sim_dt(handle_, out dt)); return dt; } }

        public int NodeCount { get { int n; Native.Check(Native.af_sim_node_count(handle_, out n)); return n; } }

        /// <summary>One step with the proximal insertion [m] and rotation [rad].</summary>
        public void Step(double insertion, double rotation)
        {
            Native.Check(Native.af_sim_step(handle_, insertion, rotation));
        }

        /// <summary>Steps from (insertion, rotation) pairs; fills `reports` when not null.</summary>
        public void Run(double[] inputs, Report[] reports)
        {
            if (inputs == null) throw new ArgumentNullException("inputs");
            if (inputs.Length % 2 != 0) throw new ArgumentException("inputs holds (insertion, rotation) pairs");
            int n = inputs.Length / 2;
            Native.Check(Native.af_sim_run(handle_, inputs, (UIntPtr)n, reports,
                                           (UIntPtr)(reports == null ? 0 : reports.Length)));
        }

        public void Reset() { Native.Check(Native.af_sim_reset(handle_)); }

        /// <summary>The scenario's own trajectory as per-step (insertion, rotation) pairs, as
        /// `angioforce simulate` feeds them.</summary>
        public double[] Trajectory()
        {
            UIntPtr n;
            Native.Check(Native.af_sim_trajectory(handle_, null, UIntPtr.Zero, out n));
            var inputs = new double[2 * (long)n.ToUInt64()];
            Native.Check(Native.af_sim_trajectory(handle_, inputs, n, out n));
            return inputs;
        }

        /// <summary>The last step's report.</summary>
        public Report Report
        {
            get
            {
                Report r;
                Native.Check(Native.af_sim_report(handle_, out r, (UIntPtr)Marshal.SizeOf(typeof(Report))));
                return r;
            }
        }

        /// <summary>Node positions [m] into `xyz` (3 per node, proximal end first); no
        /// allocation, so it may run every frame.</summary>
        public void GetNodes(double[] xyz)
        {
            if (xyz == null) throw new ArgumentNullException("xyz");
            Native.Check(Native.af_sim_nodes(handle_, xyz, (UIntPtr)xyz.Length));
        }

        public double[] Nodes { get { var x = new double[3 * NodeCount]; GetNodes(x); return x; } }

        /// <summary>Material frame per node (tangent, d1, d2: 9 per node) and radius [m];
        /// either may be null.</summary>
        public void GetFrames(double[] frames, double[] radius)
        {
            Native.Check(Native.af_sim_frames(handle_, frames, (UIntPtr)(frames == null ? 0 : frames.Length),
                                              radius, (UIntPtr)(radius == null ? 0 : radius.Length)));
        }

        /// <summary>The lumen's display surface: vertices [m] (xyz) and triangle indices.</summary>
        public void GetSurface(out float[] vertices, out uint[] triangles)
        {
            UIntPtr nv, nt;
            Native.Check(Native.af_sim_surface(handle_, null, UIntPtr.Zero, null, UIntPtr.Zero, out nv, out nt));
            vertices = new float[3 * (long)nv.ToUInt64()];
            triangles = new uint[3 * (long)nt.ToUInt64()];
            Native.Check(Native.af_sim_surface(handle_, vertices, (UIntPtr)vertices.Length, triangles,
                                               (UIntPtr)triangles.Length, out nv, out nt));
        }

        public int CenterlineBranches
        {
            get { int n; Native.Check(Native.af_sim_centerline_branches(handle_, out n)); return n; }
        }

        /// <summary>Branch points as (x, y, z, radius) [m], and the parent branch (-1: root).</summary>
        public double[] Centerline(int branch, out int parent)
        {
            UIntPtr n;
            Native.Check(Native.af_sim_centerline(handle_, branch, null, UIntPtr.Zero, out n, out parent));
            var xyzr = new double[4 * (long)n.ToUInt64()];
            Native.Check(Native.af_sim_centerline(handle_, branch, xyzr, (UIntPtr)xyzr.Length, out n, out parent));
            return xyzr;
        }

        public void LoadWeights(string path) { Native.Check(Native.af_sim_load_weights(handle_, path)); }

        /// <summary>Fusion weights (collision, friction, blood, viscous).</summary>
        public double[] Weights
        {
            get { var w = new double[4]; Native.Check(Native.af_sim_weights(handle_, w, (UIntPtr)4)); return w; }
            set
            {
                if (value == null) throw new ArgumentNullException("value");
                Native.Check(Native.af_sim_set_weights(handle_, value, (UIntPtr)value.Length));
            }
        }
    }
}

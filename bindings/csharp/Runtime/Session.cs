// A haptic session: the engine runs at its own rate (1 kHz) on its own thread. Every member is
// thread-safe; HostWrite/HostRead and GetSnapshot are lock-free towards the haptic thread, so a
// MonoBehaviour may call them every frame.
using System;
using System.Runtime.InteropServices;

namespace Angioforce
{
    public sealed class SessionOptions
    {
        public string Scenario = "aortic-arch";
        public string[] Overrides = new string[0];
        /// <summary>"virtual", "host" (the application is the device), "serial:/dev/ttyUSB0",
        /// "udp:127.0.0.1:5000".</summary>
        public string Device = "virtual";
        public double Rate = 1000.0;      // [Hz]
        public double Duration = 0.0;     // [s] 0 = until stopped
        public string WeightsPath = null;
        public double MaxForce = 5.0;     // [N]
        public double MaxTorque = 0.05;   // [N m]
        public double ForceSlew = 200.0;  // [N/s]
        public double TorqueSlew = 2.0;   // [N m/s]
        public double Watchdog = 0.050;   // [s]
        public bool FeedbackProximal = false;
        public bool Realtime = false;
        public bool PlayTrajectory = false;
        public string RecordPath = null;
    }

    public sealed class Session : IDisposable
    {
        readonly SessionHandle handle_;

        public Session(SessionOptions options)
        {
            Simulation.CheckAbi();
            if (options == null) throw new ArgumentNullException("options");
            var o = new SessionOptionsNative();
            var size = (UIntPtr)Marshal.SizeOf(typeof(SessionOptionsNative));
            Native.Check(Native.af_session_options_init(ref o, size));
            var strings = new System.Collections.Generic.List<IntPtr>();
            Func<string, IntPtr> str = s =>
            {
                if (s == null) return IntPtr.Zero;
                IntPtr p = Marshal.StringToHGlobalAnsi(s);
                strings.Add(p);
                return p;
            };
            IntPtr overrides = IntPtr.Zero;
            try
            {
                o.Scenario = str(options.Scenario);
                o.Device = str(options.Device);
                o.WeightsPath = str(options.WeightsPath);
                o.RecordPath = str(options.RecordPath);
                int n = options.Overrides == null ? 0 : options.Overrides.Length;
                if (n > 0)
                {
                    overrides = Marshal.AllocHGlobal(IntPtr.Size * n);
                    for (int i = 0; i < n; ++i) Marshal.WriteIntPtr(overrides, i * IntPtr.Size, str(options.Overrides[i]));
                }
                o.Overrides = overrides;
                o.OverrideCount = (UIntPtr)n;
                o.Rate = options.Rate;
                o.Duration = options.Duration;
                o.MaxForce = options.MaxForce;
                o.MaxTorque = options.MaxTorque;
                o.ForceSlew = options.ForceSlew;
                o.TorqueSlew = options.TorqueSlew;
                o.Watchdog = options.Watchdog;
                o.Feedback = options.FeedbackProximal ? 1 : 0;
                o.Realtime = options.Realtime ? 1 : 0;
                o.PlayTrajectory = options.PlayTrajectory ? 1 : 0;
                SessionHandle h;
                int rc = Native.af_session_create(ref o, out h);
                if (rc != 0)
                {
                    string msg = Native.LastError();
                    h.SetHandleAsInvalid();
                    throw new AngioforceException((Status)rc, msg);
                }
                handle_ = h;
            }
            finally
            {
                foreach (IntPtr p in strings) Marshal.FreeHGlobal(p);
                if (overrides != IntPtr.Zero) Marshal.FreeHGlobal(overrides);
            }
        }

        /// <summary>Stops, joins the session's threads and releases it.</summary>
        public void Dispose() { handle_.Dispose(); }

        public void Start() { Native.Check(Native.af_session_start(handle_)); }
        public void Stop() { Native.Check(Native.af_session_stop(handle_)); }

        /// <summary>Waits up to `timeout` seconds (negative: forever); true when stopped.</summary>
        public bool Wait(double timeout)
        {
            int stopped;
            Native.Check(Native.af_session_wait(handle_, timeout, out stopped));
            return stopped != 0;
        }

        public void Pause(bool paused) { Native.Check(Native.af_session_pause(handle_, paused ? 1 : 0)); }

        public void Keys(bool push, bool pull, bool rotateCcw, bool rotateCw)
        {
            Native.Check(Native.af_session_keys(handle_, push ? 1 : 0, pull ? 1 : 0, rotateCcw ? 1 : 0, rotateCw ? 1 : 0));
        }

        /// <summary>The latest snapshot; false before the first tick.</summary>
        public bool TryGetSnapshot(out Snapshot snapshot)
        {
            int rc = Native.af_session_snapshot(handle_, out snapshot, (UIntPtr)Marshal.SizeOf(typeof(Snapshot)));
            if (rc == (int)Status.WrongState) return false;
            Native.Check(rc);
            return true;
        }

        /// <summary>Node positions [m] of the latest snapshot into `xyz`; returns the count.</summary>
        public int GetNodes(double[] xyz)
        {
            int n;
            Native.Check(Native.af_session_nodes(handle_, xyz, (UIntPtr)(xyz == null ? 0 : xyz.Length), out n));
            return n;
        }

        /// <summary>Host-driven device: the handle's motion now, insertion [m], rotation [rad].
        /// Call every frame; motion older than 0.1 s counts as a lost link.</summary>
        public void HostWrite(double insertion, double rotation)
        {
            Native.Check(Native.af_session_host_write(handle_, insertion, rotation));
        }

        /// <summary>Host-driven device: the latest force command, after safety.</summary>
        public HostForce HostRead()
        {
            HostForce f;
            Native.Check(Native.af_session_host_read(handle_, out f, (UIntPtr)Marshal.SizeOf(typeof(HostForce))));
            return f;
        }
    }
}

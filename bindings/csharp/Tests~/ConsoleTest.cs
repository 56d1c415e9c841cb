// Console test of the C# binding under Mono (run by ctest as capi_csharp; Unity ignores this
// folder because its name ends in "~"):
//   1. `bend` stepped from C# for its 24 s trajectory equals `angioforce simulate`'s trace CSV
//      bit for bit, every column;
//   2. a bad scenario raises AngioforceException carrying the engine's message;
//   3. a host-driven haptic session runs 2 s and returns forces within the safety limit.
// Usage: mono ConsoleTest.exe <trace.csv written by `angioforce simulate --scenario bend`>
using System;
using System.Collections.Generic;
using System.Diagnostics;
using System.Globalization;
using System.IO;
using System.Numerics;
using System.Threading;
using Angioforce;

static class ConsoleTest
{
    static int failures = 0;

    static void Check(bool ok, string what)
    {
        if (!ok)
        {
            ++failures;
            Console.Error.WriteLine("FAILED: " + what);
        }
    }

    static double Column(Report r, string name)
    {
        switch (name)
        {
            case "t": return r.T;
            case "insertion": return r.Insertion;
            case "rotation": return r.Rotation;
            case "tip_x": return r.TipX;
            case "tip_y": return r.TipY;
            case "tip_z": return r.TipZ;
            case "f_collision": return r.FCollision;
            case "f_friction": return r.FFriction;
            case "f_blood": return r.FBlood;
            case "f_viscous": return r.FViscous;
            case "f_sum": return r.FSum;
            case "f_fused": return r.FFused;
            case "f_proximal": return r.FProximal;
            case "torque_proximal": return r.TorqueProximal;
            case "contacts": return r.Contacts;
            case "max_deformation": return r.MaxDeformation;
            case "events": return r.Events;
            case "tip_rotation": return r.TipRotation;
            case "tip_branch": return r.TipBranch;
        }
        return double.NaN;
    }

    // Mono's double.Parse is not correctly rounded in the last bit, so "bit for bit" is checked
    // exactly instead: `d` is the double nearest to the decimal `s` (round half to even), i.e.
    // the CLI's shortest round-trip text of `d` (std::to_chars) denotes exactly this double.
    static bool DenotesExactly(string s, double d)
    {
        s = s.Trim();
        bool neg = s.StartsWith("-");
        if (neg || s.StartsWith("+")) s = s.Substring(1);
        int e10 = 0;
        int ePos = s.IndexOfAny(new[] { 'e', 'E' });
        if (ePos >= 0)
        {
            e10 = int.Parse(s.Substring(ePos + 1), CultureInfo.InvariantCulture);
            s = s.Substring(0, ePos);
        }
        int dot = s.IndexOf('.');
        if (dot >= 0)
        {
            e10 -= s.Length - dot - 1;
            s = s.Remove(dot, 1);
        }
        BigInteger M = BigInteger.Parse(s, CultureInfo.InvariantCulture);
        if (double.IsNaN(d) || double.IsInfinity(d)) return false;
        if (M.IsZero) return d == 0.0 && (BitConverter.DoubleToInt64Bits(d) < 0) == neg;
        if ((d < 0) != neg || d == 0.0) return false;
        long bits = BitConverter.DoubleToInt64Bits(Math.Abs(d));
        int exp = (int)((bits >> 52) & 0x7FF);
        long frac = bits & ((1L << 52) - 1);
        BigInteger m = exp == 0 ? new BigInteger(frac) : new BigInteger(frac | (1L << 52));
        int e2 = exp == 0 ? -1074 : exp - 1075;
        // the interval of decimals that round to d, in units of 2^(e2 - 2)
        int k = e2 - 2;
        BigInteger lo = 4 * m - (frac == 0 && exp > 1 ? 1 : 2), hi = 4 * m + 2;
        BigInteger L = M * BigInteger.Pow(10, Math.Max(e10, 0)) * BigInteger.Pow(2, Math.Max(-k, 0));
        BigInteger scale = BigInteger.Pow(2, Math.Max(k, 0)) * BigInteger.Pow(10, Math.Max(-e10, 0));
        BigInteger Rlo = lo * scale, Rhi = hi * scale;
        bool even = m.IsEven;
        return (even ? L >= Rlo : L > Rlo) && (even ? L <= Rhi : L < Rhi);
    }

    static void TraceEqualsSimulate(string csvPath)
    {
        string[] lines = File.ReadAllLines(csvPath);
        string[] header = lines[0].Split(',');
        var known = new List<int>();
        for (int c = 0; c < header.Length; ++c)
            if (!double.IsNaN(Column(new Report(), header[c]))) known.Add(c);
        Check(known.Count >= 15, "the trace has the 15 columns of docs/architecture.md §3 (found " + known.Count + ")");

        using (var sim = new Simulation("bend"))
        {
            double[] inputs = sim.Trajectory();
            int n = inputs.Length / 2;
            Check(n == 24000, "bend: 24000 steps of 1 ms (got " + n + ")");
            Check(lines.Length - 1 == n, "the CSV has one row per step (" + (lines.Length - 1) + " rows)");
            int rows = Math.Min(n, lines.Length - 1);
            long compared = 0, differ = 0;
            string first = null;
            for (int i = 0; i < n; ++i)
            {
                sim.Step(inputs[2 * i], inputs[2 * i + 1]);
                if (i >= rows) continue;
                Report r = sim.Report;
                string[] f = lines[i + 1].Split(',');
                foreach (int c in known)
                {
                    double got = Column(r, header[c]);
                    ++compared;
                    if (!DenotesExactly(f[c], got))
                    {
                        ++differ;
                        if (first == null)
                            first = "row " + (i + 1) + " column " + header[c] + ": C# " +
                                    got.ToString("R", CultureInfo.InvariantCulture) + ", simulate " + f[c];
                    }
                }
            }
            Check(differ == 0, differ + " of " + compared + " values differ; first: " + first);
            Console.WriteLine("trace: " + compared + " values of " + rows + " rows, " + differ + " differ");
            Report last = sim.Report;
            Check(last.T == 24.0, "last t is 24 s");
        }
    }

    static void BadScenarioRaises()
    {
        try
        {
            using (new Simulation("bend", "instrument.radius_m=-1")) { }
            Check(false, "a negative radius raises");
        }
        catch (AngioforceException e)
        {
            Check(e.Status == Status.BadInput, "status BadInput (got " + e.Status + ")");
            Check(e.Message.Contains("instrument.radius_m"), "message names the key: " + e.Message);
            Console.WriteLine("bad scenario: " + e.Message);
        }
        try
        {
            using (new Simulation("no-such-scenario")) { }
            Check(false, "an unknown scenario raises");
        }
        catch (AngioforceException e)
        {
            Check(e.Message.Contains("unknown scenario 'no-such-scenario'"), "message: " + e.Message);
        }
        try
        {
            using (Simulation.FromJson("{\"vessel\": {\"type\": \"straight\"}, \"bogus\": 1}")) { }
            Check(false, "an unknown key raises");
        }
        catch (AngioforceException e)
        {
            Check(e.Message.Contains("bogus"), "message names the unknown key: " + e.Message);
        }
        var sim = new Simulation("straight");
        try
        {
            sim.Weights = new double[] { 0.5, 0.6, 0, 0 };
            Check(false, "weights that do not sum to 1 raise");
        }
        catch (AngioforceException e)
        {
            Check(e.Status == Status.BadArgument, "weights: status BadArgument (got " + e.Status + ")");
        }
        sim.Dispose();
        try
        {
            sim.Step(0.001, 0);
            Check(false, "stepping a disposed simulation raises");
        }
        catch (ObjectDisposedException)
        {
        }
    }

    static void HostDrivenSession()
    {
        var o = new SessionOptions { Scenario = "bend", Device = "host", MaxForce = 0.5 };
        using (var s = new Session(o))
        {
            s.Start();
            var clock = Stopwatch.StartNew();
            double maxAbs = 0;
            bool finite = true, connected = false;
            HostForce f = new HostForce();
            var nodes = new double[3 * 200];
            // the handle pushes at 50 mm/s: into the bend's wall within 2 s
            while (clock.Elapsed.TotalSeconds < 2.0)
            {
                double t = clock.Elapsed.TotalSeconds;
                s.HostWrite(0.05 * t, 0.0);
                f = s.HostRead();
                if (double.IsNaN(f.Force) || double.IsInfinity(f.Force)) finite = false;
                maxAbs = Math.Max(maxAbs, Math.Abs(f.Force));
                if (f.Connected == 1) connected = true;
                Thread.Sleep(1);
            }
            Snapshot snap;
            Check(s.TryGetSnapshot(out snap), "a snapshot");
            int n = s.GetNodes(nodes);
            s.Stop();
            Check(s.Wait(5.0), "the session stops");
            Check(finite, "forces are finite");
            Check(connected, "the host device connected");
            Check(f.Commands > 100, "force commands received: " + f.Commands);
            Check(maxAbs > 0.0, "a non-zero force came back: max " + maxAbs + " N");
            Check(maxAbs <= o.MaxForce, "|force| <= MaxForce: max " + maxAbs + " N");
            Check(snap.Report.Insertion > 0.05, "the engine followed the host: insertion " + snap.Report.Insertion);
            Check(n == 200, "200 nodes in the snapshot (got " + n + ")");
            Console.WriteLine("host session: " + f.Commands + " force commands, max |force| " +
                              maxAbs.ToString("G6", CultureInfo.InvariantCulture) + " N, ticks " + snap.Tick +
                              ", insertion " + snap.Report.Insertion.ToString("G6", CultureInfo.InvariantCulture) + " m");
        }
    }

    static int Main(string[] args)
    {
        if (args.Length < 1)
        {
            Console.Error.WriteLine("usage: ConsoleTest.exe <bend trace.csv>");
            return 2;
        }
        Console.WriteLine("angioforce " + Simulation.Version);
        // the exact comparison can fail: one ulp off is caught
        double tenth = BitConverter.Int64BitsToDouble(0x3FB999999999999AL);
        Check(DenotesExactly("0.1", tenth), "0.1 denotes 0x3FB999999999999A");
        Check(!DenotesExactly("0.1", BitConverter.Int64BitsToDouble(0x3FB999999999999BL)), "0.1 is not one ulp above");
        Check(DenotesExactly("0.30000000000000004", 0.1 + 0.2), "0.1 + 0.2");
        Check(!DenotesExactly("0.3", 0.1 + 0.2), "0.3 is not 0.1 + 0.2");
        Check(DenotesExactly("-2.5e-320", -2.5e-320) && DenotesExactly("0", 0.0), "subnormal, zero");
        TraceEqualsSimulate(args[0]);
        BadScenarioRaises();
        HostDrivenSession();
        Console.WriteLine(failures == 0 ? "PASS" : failures + " FAILED");
        return failures == 0 ? 0 : 1;
    }
}

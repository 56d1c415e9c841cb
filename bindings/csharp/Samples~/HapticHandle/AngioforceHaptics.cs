using Angioforce;
using UnityEngine;

[RequireComponent(typeof(LineRenderer))]
public class AngioforceHaptics : MonoBehaviour
{
    public string scenario = "aortic-arch";
    public MeshFilter vessel;               // optional: shows the lumen surface
    public float insertionSpeed = 0.02f;    // [m/s] while W/S are held
    public float rotationSpeed = 1.0f;      // [rad/s] while A/D are held

    Session session;
    LineRenderer line;
    double[] xyz = new double[3 * 1024];    // the snapshot holds at most 1024 nodes
    Vector3[] points;
    double insertion, rotation;             // [m], [rad]: the handle's motion
    HostForce force;

    static Vector3 ToUnity(double x, double y, double z) { return new Vector3((float)x, (float)z, (float)y); }

    void Start()
    {
        line = GetComponent<LineRenderer>();
        using (var sim = new Simulation(scenario))   // static geometry: lumen surface, radius
        {
            var radius = new double[sim.NodeCount];
            sim.GetFrames(null, radius);
            line.startWidth = line.endWidth = 2f * (float)radius[0];
            if (vessel != null)
            {
                float[] v; uint[] t;
                sim.GetSurface(out v, out t);
                var verts = new Vector3[v.Length / 3];
                for (int i = 0; i < verts.Length; ++i) verts[i] = ToUnity(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
                var tris = new int[t.Length];
                for (int i = 0; i < t.Length; i += 3)   // reversed winding: handedness changed
                { tris[i] = (int)t[i]; tris[i + 1] = (int)t[i + 2]; tris[i + 2] = (int)t[i + 1]; }
                var mesh = new Mesh();
                mesh.indexFormat = UnityEngine.Rendering.IndexFormat.UInt32;
                mesh.vertices = verts;
                mesh.triangles = tris;
                mesh.RecalculateNormals();
                vessel.mesh = mesh;
            }
        }
        session = new Session(new SessionOptions { Scenario = scenario, Device = "host", MaxForce = 3.0 });
        session.Start();                                // the haptic loop runs at 1 kHz on its own thread
    }

    void Update()
    {
        float push = (Input.GetKey(KeyCode.W) ? 1f : 0f) - (Input.GetKey(KeyCode.S) ? 1f : 0f);
        float turn = (Input.GetKey(KeyCode.A) ? 1f : 0f) - (Input.GetKey(KeyCode.D) ? 1f : 0f);
        insertion = System.Math.Max(0.0, insertion + push * insertionSpeed * Time.deltaTime);
        rotation += turn * rotationSpeed * Time.deltaTime;
        session.HostWrite(insertion, rotation);  // every frame: older than 0.1 s = link lost
        force = session.HostRead();              // the commanded force, after clamp and slew limit

        int n = session.GetNodes(xyz);           // the latest snapshot; lock-free
        if (points == null || points.Length != n) { points = new Vector3[n]; line.positionCount = n; }
        for (int i = 0; i < n; ++i) points[i] = ToUnity(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
        line.SetPositions(points);
    }

    void OnGUI()
    {
        GUI.Label(new Rect(10, 10, 600, 24),
                  string.Format("commanded force {0:F3} N, torque {1:F5} N m{2}", force.Force, force.Torque,
                                force.Connected == 1 ? "" : "  (link lost: force ramped to 0)"));
    }

    void OnDestroy()
    {
        if (session != null) session.Dispose();  // stops and joins the haptic thread
    }
}

// The few UnityEngine declarations the package's sample uses, so that the Mono test compiles
// the sample (Samples~/HapticHandle) against the binding: this checks our code's use of the
// binding, not Unity itself. Signatures as in Unity's scripting reference.
namespace UnityEngine
{
    public class Object { }
    public class Component : Object { public T GetComponent<T>() { return default(T); } }
    public class Behaviour : Component { }
    public class MonoBehaviour : Behaviour { }
    [System.AttributeUsage(System.AttributeTargets.Class)]
    public sealed class RequireComponent : System.Attribute { public RequireComponent(System.Type t) { } }
    public struct Vector3 { public float x, y, z; public Vector3(float x, float y, float z) { this.x = x; this.y = y; this.z = z; } }
    public struct Rect { public Rect(float x, float y, float w, float h) { } }
    public enum KeyCode { A, D, S, W }
    public static class Input { public static bool GetKey(KeyCode k) { return false; } }
    public static class Time { public static float deltaTime { get { return 0.016f; } } }
    public static class GUI { public static void Label(Rect r, string text) { } }
    public class LineRenderer : Component
    {
        public float startWidth, endWidth;
        public int positionCount;
        public void SetPositions(Vector3[] p) { }
    }
    public class Mesh : Object
    {
        public Rendering.IndexFormat indexFormat;
        public Vector3[] vertices;
        public int[] triangles;
        public void RecalculateNormals() { }
    }
    public class MeshFilter : Component { public Mesh mesh; }
    namespace Rendering { public enum IndexFormat { UInt16, UInt32 } }
}

using System;

namespace Angioforce
{
    /// <summary>A failed call into the engine; Message is the engine's one-line message
    /// (e.g. "bend.json: instrument.radius_m = -1 must be > 0").</summary>
    public class AngioforceException : Exception
    {
        public Status Status { get; private set; }

        public AngioforceException(Status status, string message) : base(message)
        {
            Status = status;
        }
    }
}

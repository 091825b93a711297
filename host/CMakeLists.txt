# host: see its issue; filled in by the component's implementation.

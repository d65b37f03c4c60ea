"""Planning the policy sequence (paper Sec. IV-D, V): domain screening, the prepares graph, A*, D*
Lite."""

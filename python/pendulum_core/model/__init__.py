"""The model's Python face: parameters and presets, closed-loop simulation, the classical
controller and its tuning, context policies, the Gymnasium environments and a renderer."""

"""Inverse kinematics of the 22-DoF body: LM solver, closed-form Jacobian, per-frame/sequence/stream solves, CLI driver."""

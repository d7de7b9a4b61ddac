"""airship-sitl onboard computer: ECS + FCS of the paper behind a HIL-ready MAVLink boundary.

Modules: params (parameter table), clock (lockstep / wall clocks), scheduler,
mission (profile + references eq 34-37), ecs (eq 38-45), estimator + fcs (eq 46-51),
records (sample, command, status), phases (state machine), alarms, vehicle (the step function;
api: the Vehicle protocol the ground services use),
hil_link (the plant boundary), app + cli (the SITL run), inproc_plant (the only
bridge to ``plant``), services (ground link).
"""

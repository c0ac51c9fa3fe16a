"""busopt: bus suspension design and ride comfort in the pitch plane.

A bus is a rigid body on one linear spring and damper per axle (half-car, or the seed paper's
one-DOF model); it crosses a road of smooth features at constant speed. busopt writes the equations
in CasADi, integrates them with CVODES phase by phase, and reports the motion of every seat, its
ISO 2631-1 comfort, the speed limit a road allows and the springs that serve a bus best.
Units are SI throughout: m, s, kg, N (stiffness N/m, damping N s/m), speeds in m/s, accelerations
in m/s^2. Positions on the body (seats) are metres behind the front axle; positions on the road
are metres of front-wheel travel from where the front wheel meets the first feature.

Example
-------
>>> from busopt.bus import Bus
>>> from busopt.road import Hump, Route
>>> from busopt.simulate import simulate
>>> bus = Bus.city_bus_12m()                     # or Bus.yutong_zk6105(), or Bus(mass=..., ...)
>>> result = simulate(bus, Hump(height=0.075, chord=3.7), speed=5.0, seats=[8.5], comfort=True)
>>> result.windows                               # phase windows: front on the hump, neither, rear
['all', 'I', 'between', 'III', 'tail']
>>> round(result.peak("seat@8.5", "acceleration"), 2)           # continuous peak |a| [m/s^2]
2.83
>>> from busopt.comfort import comfort_metrics
>>> round(comfort_metrics(result, "seat@8.5")["weighted_rms"], 3)   # ISO 2631-1 a_w [m/s^2] until the rear wheel is off
0.493
>>> result.warnings                              # where the linear model leaves its range: none
()
>>> two = Route(((0.0, Hump(0.075, 3.7)), (30.0, Hump(0.075, 3.7))))   # features at 0 m and 30 m
>>> simulate(bus, two, 5.0).windows[1:5]
['1:I', '1:between', '1:III', 'gap 1-2']

Modules (data flows down the list)
----------------------------------
:mod:`busopt.bus`
    :class:`~busopt.bus.Bus` (frozen, validated; presets ``Bus.yutong_zk6105()``,
    ``Bus.city_bus_12m()``, ``Bus.preset(name)``), :class:`~busopt.bus.ParameterError` (every user
    error: one line naming the field, the value and what is allowed).
:mod:`busopt.road`
    Road features ``CosineSection(amplitude, wavelength, periods)``, ``Bump(height, length)``,
    ``Hump(height, chord)``, ``Table(height, ramp_length, plateau_length)``,
    ``Profile(x, y)`` / ``Profile.from_csv(path)``; ``Route(((position, feature), ...))`` places
    several, ``Route.single(feature)`` one.
:mod:`busopt.simulate`
    ``simulate(bus, route_or_feature, speed, seats=..., model="halfcar", tail=20.0,
    comfort=False)`` -> :class:`~busopt.simulate.SimulationResult`: numpy arrays ``x``, ``t``,
    ``phase``, ``points[name]`` (``front_axle``, ``rear_axle``, ``seat@X``: displacement, velocity,
    acceleration, jerk, deflection at the axles), ``peak(point, quantity, window)``,
    ``point_at(x)``, ``summary()``, ``to_csv(path)``, ``warnings``. ``SolverOptions`` sets
    tolerances and the output grid; ``plan_phases`` shows the phases and their labels.
:mod:`busopt.validity`
    Where the linear model stops describing a bus: speeds above ``MAX_SPEED`` (40 m/s) are
    rejected; an axle at ``|a| >= g``, a deflection above 0.08 m and an implausible road are
    :class:`~busopt.validity.RangeWarning` records on every result.
:mod:`busopt.weighting`, :mod:`busopt.comfort`
    ISO 2631-1 Wk/Wf weightings; ``comfort_metrics(result, point, window)`` (a_w, VDV, MTVV,
    MSDV, crest factor, comfort label), ``ComfortCriterion(metric, limit)``.
:mod:`busopt.seats`
    ``comfort_report(bus, route, speeds, ...)`` -> :class:`~busopt.seats.ComfortReport`: every
    metric at every seat row, the rows ranked; ``default_seat_rows(bus)``.
:mod:`busopt.speed_limit`
    ``speed_limits(bus, routes, SpeedLimitSettings(...), ...)`` ->
    :class:`~busopt.speed_limit.SpeedLimitResult`: the highest comfortable crossing speed per road
    and the comfortable speed bands.
:mod:`busopt.optimize`
    ``optimize(bus, routes, speeds, OptimizeSettings(...), ...)`` ->
    :class:`~busopt.optimize.DesignResult`: spring stiffnesses (and damping) by IPOPT over roads x
    speeds x load cases, with sag, travel and comfort constraints.

Every result is frozen, holds plain data (numpy arrays, floats, str, tuples, dicts) and is
picklable; it has ``success``, ``status``, ``message`` and ``to_dict()`` (the JSON the command
writes). The computation modules write no file, draw nothing and print nothing: progress goes to
the ``progress`` callback the caller passes.
:mod:`busopt.sensitivity`
    ``sensitivity(bus, routes, SensitivitySettings(...), speeds=..., ...)`` ->
    :class:`~busopt.sensitivity.SensitivityResult`: exact local derivatives and elasticities of
    the comfort criteria with respect to every bus, speed and road parameter (CVODES forward
    sensitivities), a tornado by re-simulation and the speed limit's derivatives.
:mod:`busopt.loads`
    Static axle loads under longitudinal acceleration (the paper's Eq. 5).
:mod:`busopt.config`
    ``load_config(path)``: a TOML run configuration as a checked :class:`~busopt.config.RunConfig`.
:mod:`busopt.commands`, :mod:`busopt.cli`
    The ``busopt`` command (``simulate``, ``comfort``, ``loads``, ``optimize``, ``speed-limit``,
    ``sensitivity``, ``study paper``); ``busopt COMMAND --help``. One module per command reads the config, calls the
    API above, writes the output folder (files, figures) and prints; ``cli`` parses the command line.
"""

__version__ = "0.1.0"

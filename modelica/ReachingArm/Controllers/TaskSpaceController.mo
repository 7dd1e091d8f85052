within ReachingArm.Controllers;
block TaskSpaceController "Task-space feedback with internal forces, Eq. (14), and the virtual spring-damper, Eq. (43)"
  parameter Real k(unit = "N/m", min = 1e-9) = 10 "Virtual spring stiffness, K = k I2";
  parameter Real ke[9](each unit = "N") = {25, 25, 25, 25, 25, 25, 25, 25, 25} "Internal-force vector";
  parameter Real zeta(unit = "1", min = 0) = 0 "Virtual damper ratio: task-space damping zeta*sqrt(k*mRef) (Eq. 43)";
  parameter Real mRef(unit = "kg", min = 1e-9) = 1 "Reference mass that makes Eq. (43)'s zeta sqrt(k) a damping coefficient";
  parameter Real xd[2](each unit = "m") = {-0.40, 0.20} "Desired end point";
  ReachingArm.Interfaces.RealInput x[2](each unit = "m") "End point" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-120, 80})));
  ReachingArm.Interfaces.RealInput v[2](each unit = "m/s") "End-point velocity" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-120, 40})));
  ReachingArm.Interfaces.RealInput J[2, 3](each unit = "m") "Task Jacobian" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-120, 0})));
  ReachingArm.Interfaces.RealInput W[3, 9](each unit = "m") "Moment-arm matrix" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-120, -40})));
  ReachingArm.Interfaces.RealInput p[9](each unit = "1") "Diagonal of P" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {-120, -80})));
  ReachingArm.Interfaces.RealOutput abar[9](each unit = "N") "Muscle inputs, saturated to abar >= 0" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {110, 40})));
  ReachingArm.Interfaces.RealOutput abarRaw[9](each unit = "N") "Muscle inputs before saturation" annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, origin = {110, -40})));
  Real Wbar[3, 9](each unit = "m") "Wbar = W P";
  Real Fx[2](each unit = "N") "Virtual spring-damper force k dx + zeta sqrt(k mRef) xdot (opposes the velocity)";
  Real A[3, 3](each unit = "m2") "Wbar Wbar'";
  Real y[3](each unit = "N/m") "Solution of (Wbar Wbar') y = J' Fx + Wbar ke";
protected
  // A co-simulation master may step the controller before any plant output reaches it
  // (fmpy.ssp starts every connection at 0). The arm's p = b/(b + |vm|) is never 0, so p = 0
  // means no outputs yet; then Wbar = 0, whose pseudo-inverse is 0, and Eq. (14) gives
  // abar = ke: a regular stand-in for the zero Wbar Wbar' gives exactly that. A singular
  // Wbar Wbar' of an actual arm posture stays an error.
  parameter Real aZero(unit = "m2", min = 1e-9) = 1 "Stands in for Wbar Wbar' while p = 0 (no plant outputs yet)";
equation
  for j in 1:9 loop
    Wbar[:, j] = W[:, j]*p[j];
  end for;
  Fx = k*(x - xd) + zeta*sqrt(k*mRef)*v;
  A = Wbar*transpose(Wbar);
  // -Wbar+ J' Fx + (I - Wbar+ Wbar) ke = ke - Wbar' y, with Wbar+ = Wbar' (Wbar Wbar')^-1:
  // one linear solve instead of an explicit inverse.
  (A + (if sum(p) > 0 then 0 else aZero)*identity(3))*y = transpose(J)*Fx + Wbar*ke;
  abarRaw = ke - transpose(Wbar)*y;
  // max, not an if-expression: the same values, and casadi's derivative of it has no branch
  // (an if-expression per input gives the Jacobian code hundreds of branches, which gcc -O2
  // takes a minute to compile)
  for i in 1:9 loop
    abar[i] = max(abarRaw[i], 0.0);
  end for;
  annotation(Documentation(info = "<html><p>Units of Eq. (43): the paper writes the damper as zeta sqrt(k) xdot with k in N/m. A force needs a damping coefficient in N.s/m = kg/s, and sqrt(k) has the unit kg^(1/2)/s, so the term is read as zeta sqrt(k mRef) xdot with the reference mass mRef = 1 kg: zeta stays dimensionless and, for a point mass M on the spring k, zeta = 2 sqrt(M/mRef) times the damping ratio. Numerically this is the paper's zeta sqrt(k).</p></html>"), Icon(coordinateSystem(extent = {{-100, -100}, {100, 100}}), graphics = {Rectangle(extent = {{-100, 100}, {100, -100}}, lineColor = {0, 0, 0}, fillColor = {255, 255, 255}, fillPattern = FillPattern.Solid), Text(extent = {{-90, 40}, {90, -40}}, textString = "Eq. (14), (43)"), Text(extent = {{-150, 150}, {150, 110}}, textString = "%name", textColor = {0, 0, 255})}));
end TaskSpaceController;

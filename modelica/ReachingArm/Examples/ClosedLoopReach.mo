within ReachingArm.Examples;
model ClosedLoopReach "The paper's reaching experiment: the musculo-skeletal arm under the task-space controller"
  parameter Real xd[2](each unit = "m") = {-0.40, 0.20} "Target end point (default: middle range, Table 3)";
  parameter Real k(unit = "N/m") = 10 "Virtual spring stiffness";
  parameter Real ke[9](each unit = "N") = {25, 25, 25, 25, 25, 25, 25, 25, 25} "Internal-force vector";
  parameter Real zeta(unit = "1") = 0 "Virtual damper ratio (Eq. 43)";
  parameter Real theta0[3](each unit = "rad") = {0.8963487439467278, 0.9849067501929201, 0.5235987755982988} "Initial joint angles";
  parameter Real l0[9](each unit = "m") = {0.12215, 0.06269, 0.13886, 0.10639, 0.35992, 0.26021, 0.25092, 0.20821, 0.31863} "Muscle rest lengths";
  parameter Real c0(unit = "N.s/m") = 0.2 "Intrinsic muscle viscosity";
  ReachingArm.Interfaces.RealOutput x[2](each unit = "m") "End point";
  ReachingArm.Interfaces.RealOutput v[2](each unit = "m/s") "End-point velocity";
  output Real theta[3](each unit = "rad") "Joint angles";
  output Real omega[3](each unit = "rad/s") "Joint angular velocities";
  ReachingArm.Interfaces.RealOutput abar[9](each unit = "N") "Muscle inputs from the controller";
  ReachingArm.Interfaces.RealOutput abarRaw[9](each unit = "N") "Controller output before saturation (negative: that muscle is saturated at 0)";
  ReachingArm.Interfaces.RealOutput F[9](each unit = "N") "Muscle forces";
  ReachingArm.Interfaces.RealOutput Ekin(unit = "J") "Kinetic energy";
  output Real E(unit = "J") "Energy of Eq. (19): kinetic energy plus virtual spring energy";
  ReachingArm.MusculoskeletalArm plant(l0 = muscleRestLengths, c0 = muscleViscosity, theta0 = startAngles) "Arm and muscles";
  ReachingArm.Controllers.TaskSpaceController controller(k = springStiffness, ke = internalForceVector, zeta = damperZeta, xd = targetPoint) "Eq. (14) with Eq. (43)";
protected
  // Aliases with names found nowhere inside the components: pymoca 0.12 looks up a
  // modifier's value in the component's own scope first (see MusculoskeletalArm).
  parameter Real targetPoint[2](each unit = "m") = xd "Alias of xd";
  parameter Real springStiffness(unit = "N/m") = k "Alias of k";
  parameter Real internalForceVector[9](each unit = "N") = ke "Alias of ke";
  parameter Real damperZeta(unit = "1") = zeta "Alias of zeta";
  parameter Real startAngles[3](each unit = "rad") = theta0 "Alias of theta0";
  parameter Real muscleRestLengths[9](each unit = "m") = l0 "Alias of l0";
  parameter Real muscleViscosity(unit = "N.s/m") = c0 "Alias of c0";
equation
  // the loop
  connect(plant.x, controller.x);
  connect(plant.v, controller.v);
  connect(plant.J, controller.J);
  connect(plant.W, controller.W);
  connect(plant.p, controller.p);
  connect(controller.abar, plant.abar);
  // what the experiment shows
  connect(plant.x, x);
  connect(plant.v, v);
  connect(controller.abar, abar);
  connect(controller.abarRaw, abarRaw);
  connect(plant.F, F);
  connect(plant.Ekin, Ekin);
  // the states are the skeleton's, two levels down: equations, not connections
  theta = plant.arm.theta;
  omega = plant.arm.omega;
  E = Ekin + 0.5*k*((x[1] - xd[1])^2 + (x[2] - xd[2])^2);
end ClosedLoopReach;

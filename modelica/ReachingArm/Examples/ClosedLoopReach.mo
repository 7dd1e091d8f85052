within ReachingArm.Examples;
model ClosedLoopReach "The paper's reaching experiment: the musculo-skeletal arm under the task-space controller"
  parameter Real xd[2](each unit = "m") = {-0.40, 0.20} "Target end point (default: middle range, Table 3)";
  parameter Real k(min = 0, unit = "N/m") = 10 "Virtual spring stiffness";
  parameter Real ke[9](each min = 0, each unit = "N") = {25, 25, 25, 25, 25, 25, 25, 25, 25} "Internal-force vector";
  parameter Real zeta(min = 0, unit = "1") = 0 "Virtual damper ratio (Eq. 43)";
  parameter Real theta0[3](each unit = "rad") = {0.8963487439467278, 0.9849067501929201, 0.5235987755982988} "Initial joint angles";
  parameter Real l0[9](each unit = "m", each min = 0) = {l0Scale*ReachingArm.Muscles.Functions.monoArticularLength(r1, s1, 1, theta0[1]), l0Scale*ReachingArm.Muscles.Functions.monoArticularLength(r2, s2, -1, theta0[1]), l0Scale*ReachingArm.Muscles.Functions.monoArticularLength(s3, r3, 1, theta0[2]), l0Scale*ReachingArm.Muscles.Functions.monoArticularLength(s4, r4, -1, theta0[2]), l0Scale*ReachingArm.Muscles.Functions.biArticularLength(w51, w52, L[1], 1, theta0[1], theta0[2]), l0Scale*ReachingArm.Muscles.Functions.biArticularLength(w61, w62, L[1], -1, theta0[1], theta0[2]), l0Scale*ReachingArm.Muscles.Functions.monoArticularLength(s7, r7, 1, theta0[3]), l0Scale*ReachingArm.Muscles.Functions.monoArticularLength(s8, r8, -1, theta0[3]), l0Scale*ReachingArm.Muscles.Functions.biArticularLength(w91, w92, L[2], 1, theta0[2], theta0[3])} "Muscle rest lengths (default: l0Scale times each muscle's length at theta0, Eq. (1))";
  parameter Real l0Scale(unit = "1", min = 1e-9) = 1 "Scale of the default rest lengths l0 (used where l0 is not set)";
  parameter Real c0(min = 0, unit = "N.s/m") = 0.2 "Intrinsic muscle viscosity";
  // The rest of the plant's parameters, under the plant FMU's names, so that one
  // closed-loop run can take any arm.
  parameter Real L[3](each min = 0, each unit = "m") = {0.31, 0.27, 0.15} "Link lengths (Table 1)";
  parameter Real m[3](each min = 0, each unit = "kg") = {1.93, 1.32, 0.35} "Link masses (Table 1)";
  parameter Real Ic[3](each min = 0, each unit = "kg.m2") = {0.0141, 0.0120, 0.0010} "Link inertias about their mass centres (Table 1)";
  parameter Real lg[3](each min = 0, each unit = "m") = {0.165, 0.135, 0.075} "Joint to mass-centre distances (Table 1)";
  parameter Real r1(min = 0, unit = "m") = 0.055 "Mono-articular muscle l1 (shoulder): distance r1 on the trunk (Table 2)";
  parameter Real s1(min = 0, unit = "m") = 0.080 "Mono-articular muscle l1 (shoulder): distance s1 on the upper arm (Table 2)";
  parameter Real r2(min = 0, unit = "m") = 0.055 "Mono-articular muscle l2 (shoulder): distance r2 on the trunk (Table 2)";
  parameter Real s2(min = 0, unit = "m") = 0.080 "Mono-articular muscle l2 (shoulder): distance s2 on the upper arm (Table 2)";
  parameter Real r3(min = 0, unit = "m") = 0.030 "Mono-articular muscle l3 (elbow): distance r3 on the forearm (Table 2)";
  parameter Real s3(min = 0, unit = "m") = 0.120 "Mono-articular muscle l3 (elbow): distance s3 on the upper arm (Table 2)";
  parameter Real r4(min = 0, unit = "m") = 0.030 "Mono-articular muscle l4 (elbow): distance r4 behind the elbow, on the forearm line (Table 2)";
  parameter Real s4(min = 0, unit = "m") = 0.120 "Mono-articular muscle l4 (elbow): distance s4 on the upper arm (Table 2)";
  parameter Real w51(min = 0, unit = "m") = 0.040 "Bi-articular muscle l5 (shoulder, elbow): distance from the shoulder on the trunk (Table 2)";
  parameter Real w52(min = 0, unit = "m") = 0.045 "Bi-articular muscle l5 (shoulder, elbow): distance from the elbow on the forearm (Table 2)";
  parameter Real w61(min = 0, unit = "m") = 0.040 "Bi-articular muscle l6 (shoulder, elbow): distance from the shoulder on the trunk line (Table 2)";
  parameter Real w62(min = 0, unit = "m") = 0.045 "Bi-articular muscle l6 (shoulder, elbow): distance from the elbow behind it, on the forearm line (Table 2)";
  parameter Real r7(min = 0, unit = "m") = 0.035 "Mono-articular muscle l7 (wrist): distance r7 on the hand (Table 2)";
  parameter Real s7(min = 0, unit = "m") = 0.220 "Mono-articular muscle l7 (wrist): distance s7 on the forearm (Table 2)";
  parameter Real r8(min = 0, unit = "m") = 0.050 "Mono-articular muscle l8 (wrist): distance r8 behind the wrist, on the hand line (Table 2)";
  parameter Real s8(min = 0, unit = "m") = 0.250 "Mono-articular muscle l8 (wrist): distance s8 on the forearm (Table 2)";
  parameter Real w91(min = 0, unit = "m") = 0.040 "Bi-articular muscle l9 (elbow, wrist): distance from the elbow on the upper arm (Table 2)";
  parameter Real w92(min = 0, unit = "m") = 0.030 "Bi-articular muscle l9 (elbow, wrist): distance from the wrist on the hand (Table 2)";
  parameter Real omega0[3](each unit = "rad/s") = {0.0, 0.0, 0.0} "Initial joint angular velocities (default: at rest)";
  ReachingArm.Interfaces.RealOutput x[2](each unit = "m") "End point";
  ReachingArm.Interfaces.RealOutput v[2](each unit = "m/s") "End-point velocity";
  output Real theta[3](each unit = "rad") "Joint angles";
  output Real omega[3](each unit = "rad/s") "Joint angular velocities";
  ReachingArm.Interfaces.RealOutput abar[9](each unit = "N") "Muscle inputs from the controller";
  ReachingArm.Interfaces.RealOutput abarRaw[9](each unit = "N") "Controller output before saturation (negative: that muscle is saturated at 0)";
  ReachingArm.Interfaces.RealOutput F[9](each unit = "N") "Muscle forces";
  ReachingArm.Interfaces.RealOutput Ekin(unit = "J") "Kinetic energy";
  output Real E(unit = "J") "Energy of Eq. (19): kinetic energy plus virtual spring energy";
  // every other output of the plant, under its name there
  ReachingArm.Interfaces.RealOutput J[2, 3](each unit = "m") "Task Jacobian, Eq. (6)";
  ReachingArm.Interfaces.RealOutput W[3, 9](each unit = "m") "Moment-arm matrix W = -(dl/dtheta)', tau = W F, vm = W' omega (Eq. 2-3)";
  ReachingArm.Interfaces.RealOutput p[9](each unit = "1") "Diagonal of P, p = b/(b + |vm|) (Eq. 12)";
  ReachingArm.Interfaces.RealOutput lm[9](each unit = "m") "Muscle lengths, Eq. (1)";
  ReachingArm.Interfaces.RealOutput vm[9](each unit = "m/s") "Muscle shortening velocities";
  ReachingArm.Interfaces.RealOutput tau[3](each unit = "N.m") "Joint torques tau = W F, Eq. (3)";
  ReachingArm.Interfaces.RealOutput H[3, 3](each unit = "kg.m2") "Inertia matrix H(theta) of Eq. (15)";
  ReachingArm.Interfaces.RealOutput momentum[3](each unit = "N.m.s") "Generalised momentum H omega";
  ReachingArm.Interfaces.RealOutput joints[4, 2](each unit = "m") "Positions of shoulder (origin), elbow, wrist and end point; row = joint";
  ReachingArm.Interfaces.RealOutput origin[9, 2](each unit = "m") "Proximal attachment point of each muscle; |insertion - origin| = lm";
  ReachingArm.Interfaces.RealOutput insertion[9, 2](each unit = "m") "Distal attachment point of each muscle";
  ReachingArm.Interfaces.RealOutput damping[9](each unit = "N.s/m") "Muscle damping coefficients p (a c + c0), a the clamped input, c of Eq. (13)";
  ReachingArm.Interfaces.RealOutput D[2, 2](each unit = "N.s/m") "End-point damping matrix of Eq. (41), F_D = -D xdot: (J')+ W P (A C + C0) W' J+";
  ReachingArm.MusculoskeletalArm plant(L = plantL, m = plantM, Ic = plantIc, lg = plantLg, r1 = plantR1, s1 = plantS1, r2 = plantR2, s2 = plantS2, r3 = plantR3, s3 = plantS3, r4 = plantR4, s4 = plantS4, w51 = plantW51, w52 = plantW52, w61 = plantW61, w62 = plantW62, r7 = plantR7, s7 = plantS7, r8 = plantR8, s8 = plantS8, w91 = plantW91, w92 = plantW92, l0 = muscleRestLengths, c0 = muscleViscosity, theta0 = startAngles, omega0 = startVelocities) "Arm and muscles";
  ReachingArm.Controllers.TaskSpaceController controller(k = springStiffness, ke = internalForceVector, zeta = damperZeta, xd = targetPoint) "Eq. (14) with Eq. (43)";
protected
  // Aliases with names found nowhere inside the components, the plant's own aliases
  // included: pymoca 0.12 looks up a modifier's value in the component's own scope first
  // (see MusculoskeletalArm).
  parameter Real targetPoint[2](each unit = "m") = xd "Alias of xd";
  parameter Real springStiffness(unit = "N/m") = k "Alias of k";
  parameter Real internalForceVector[9](each unit = "N") = ke "Alias of ke";
  parameter Real damperZeta(unit = "1") = zeta "Alias of zeta";
  parameter Real startAngles[3](each unit = "rad") = theta0 "Alias of theta0";
  parameter Real startVelocities[3](each unit = "rad/s") = omega0 "Alias of omega0";
  parameter Real muscleRestLengths[9](each unit = "m") = l0 "Alias of l0";
  parameter Real muscleViscosity(unit = "N.s/m") = c0 "Alias of c0";
  parameter Real plantL[3](each unit = "m") = L "Alias of L";
  parameter Real plantM[3](each unit = "kg") = m "Alias of m";
  parameter Real plantIc[3](each unit = "kg.m2") = Ic "Alias of Ic";
  parameter Real plantLg[3](each unit = "m") = lg "Alias of lg";
  parameter Real plantR1(unit = "m") = r1 "Alias of r1";
  parameter Real plantS1(unit = "m") = s1 "Alias of s1";
  parameter Real plantR2(unit = "m") = r2 "Alias of r2";
  parameter Real plantS2(unit = "m") = s2 "Alias of s2";
  parameter Real plantR3(unit = "m") = r3 "Alias of r3";
  parameter Real plantS3(unit = "m") = s3 "Alias of s3";
  parameter Real plantR4(unit = "m") = r4 "Alias of r4";
  parameter Real plantS4(unit = "m") = s4 "Alias of s4";
  parameter Real plantW51(unit = "m") = w51 "Alias of w51";
  parameter Real plantW52(unit = "m") = w52 "Alias of w52";
  parameter Real plantW61(unit = "m") = w61 "Alias of w61";
  parameter Real plantW62(unit = "m") = w62 "Alias of w62";
  parameter Real plantR7(unit = "m") = r7 "Alias of r7";
  parameter Real plantS7(unit = "m") = s7 "Alias of s7";
  parameter Real plantR8(unit = "m") = r8 "Alias of r8";
  parameter Real plantS8(unit = "m") = s8 "Alias of s8";
  parameter Real plantW91(unit = "m") = w91 "Alias of w91";
  parameter Real plantW92(unit = "m") = w92 "Alias of w92";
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
  connect(plant.J, J);
  connect(plant.W, W);
  connect(plant.p, p);
  connect(plant.lm, lm);
  connect(plant.vm, vm);
  connect(plant.tau, tau);
  connect(plant.H, H);
  connect(plant.momentum, momentum);
  connect(plant.joints, joints);
  connect(plant.origin, origin);
  connect(plant.insertion, insertion);
  connect(plant.damping, damping);
  connect(plant.D, D);
  // the states are the skeleton's, two levels down: equations, not connections
  theta = plant.arm.theta;
  omega = plant.arm.omega;
  E = Ekin + 0.5*k*((x[1] - xd[1])^2 + (x[2] - xd[2])^2);
end ClosedLoopReach;

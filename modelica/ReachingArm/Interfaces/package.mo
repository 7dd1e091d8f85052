within ReachingArm;
package Interfaces "Connectors of the arm model"
  annotation(Documentation(info = "<html><p>The mechanical connectors are balanced (MLS 9.3.1): one potential and one flow. A Modelica Standard Library component would get the joint velocity as der(phi) itself; pymoca, which builds the FMUs, does no index reduction, so the arm, which owns the state omega, sends the velocities to the muscle paths as causal signals. <code>RealInput</code> and <code>RealOutput</code> are defined here exactly as in Modelica.Blocks.Interfaces, so that the package needs no library and connects to Modelica.Blocks.</p></html>"));
end Interfaces;

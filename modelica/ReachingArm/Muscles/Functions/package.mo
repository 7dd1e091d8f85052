within ReachingArm.Muscles;
package Functions "Muscle path lengths of Eq. (1), as functions of the joint angles"
end Functions;

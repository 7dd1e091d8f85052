within ReachingArm;
package Data "Parameter records of the arm"
end Data;

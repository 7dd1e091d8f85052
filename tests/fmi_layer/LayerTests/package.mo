within;
package LayerTests "Small models that exercise the FMI layer and the generator through the real pipeline"
end LayerTests;

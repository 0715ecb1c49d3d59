// Uses an installed mimic as another project would: the bundled camera,
// model and robot from the package's data folder, projection, forward
// kinematics of the model and of Robonaut 2 (which needs the libraries
// libmimic links privately: urdfdom, assimp). Prints one line of figures.
#include <cstdio>
#include <exception>
#include <string>

#include "mimic/core/camera.h"
#include "mimic/csv_columns.h"
#include "mimic/model/model.h"
#include "mimic/robot/robot.h"

int main() {
  try {
    const std::string data = MIMIC_INSTALLED_DATA_DIR;
    const mimic::Camera camera = mimic::LoadCamera(data + "/cameras/seed_640x480.yaml");
    const mimic::Model model = mimic::LoadModel(data + "/models/right_arm.yaml");
    const mimic::ModelPose pose = mimic::ForwardKinematics(model, mimic::ZeroArticulation(model));
    const mimic::Robot robot = mimic::LoadRobot(data + "/robots/r2/r2.urdf.xml", false);
    const Eigen::Vector2d pixel = camera.Project(Eigen::Vector3d(0.1, 0.0, 1.0));
    std::printf("consumer: fx %.1f pixel %.2f %.2f links %zu joints %zu robot joints %zu %s\n",
                camera.fx, pixel.x(), pixel.y(), model.links.size(),
                mimic::JointPositions(model, pose).size(), robot.joints.size(),
                mimic::CsvColumns("joints.csv"));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: error: %s\n", e.what());
    return 1;
  }
}

from uavuq_bayes.datagen import main

main()
